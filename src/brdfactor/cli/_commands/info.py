"""``brdfactor info``: the description of a source (the arguments: :mod:`brdfactor.cli.info`)."""
from __future__ import annotations

import json
import os

from ..._json import to_jsonable
from ...factor.model import FactoredBRDF
from ...registry import detect_format, open_source, split_file_spec


def describe(spec) -> dict:
    """The JSON-able description ``brdfactor info`` prints."""

    src = open_source(spec)
    d = dict(src.info())
    d["spec"] = os.fspath(spec)
    parts = split_file_spec(os.fspath(spec))
    if parts is not None:
        path = parts[0]
        d["format"] = detect_format(path, claimed=True).name
        if path.is_file():
            d["file_bytes"] = path.stat().st_size
    if isinstance(src, FactoredBRDF):
        d["storage_bytes_16bit"] = src.storage_bytes(16)
        d["texture_range"] = [[float(t.min()), float(t.max())] for t in src.textures]
    return to_jsonable(d)


def _fmt(v, width=70) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list) and v and all(isinstance(x, (int, float)) for x in v):
        s = "[" + ", ".join(_fmt(x) for x in v) + "]"
    else:
        s = json.dumps(v) if not isinstance(v, str) else v
    return s if len(s) <= width else s[:width - 3] + "..."


def _rows(d: dict, prefix: str = ""):
    for k, v in d.items():
        if isinstance(v, dict) and v:
            yield from _rows(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def run(args) -> int:
    d = describe(args.source)
    if args.json:
        print(json.dumps(d, indent=2))
        return 0
    first = ("name", "kind", "format", "isotropic", "reciprocal", "measured", "samples", "nan",
             "negative", "zero", "invalid_total")
    main = {k: d[k] for k in first if k in d}
    if "layout" in d:
        lay = d["layout"]
        main["layout"] = f"{lay['name']}  " + " · ".join(
            f"{lay['texture_names'][t]}({p})" for p, t in lay["factors"])
        main["maps"] = ", ".join(d.get("maps", []))
        main["resolutions"] = ", ".join(f"{lay['texture_names'][k]} {w}×{h}"
                                        for k, (h, w) in enumerate(d.get("resolutions", [])))
        main["alpha"] = d.get("alpha")
        main["texels"] = d.get("texels")
        if d.get("interpolation"):
            main["interpolation"] = f"{d['interpolation']} (8-bit storage {d.get('storage_8bit')})"
        main["storage"] = (f"{d.get('storage_bytes_8bit')} B at 8 bit, "
                           f"{d.get('storage_bytes_16bit')} B at 16 bit")
    rest = {k: v for k, v in d.items() if k not in main and k not in (
        "layout", "maps", "resolutions", "storage_bytes_8bit", "storage_bytes_16bit", "meta", "interpolation",
        "storage_8bit")}
    width = max(len(k) for k, _ in list(_rows(main)) + list(_rows(rest)) + list(
        _rows({"meta": d.get("meta") or {}}))) + 2
    for k, v in list(_rows(main)) + list(_rows(rest)):
        print(f"{k:<{width}}{_fmt(v)}")
    meta = d.get("meta")
    if meta:
        print("meta:")
        for k, v in _rows(meta):
            print(f"  {k:<{width - 2}}{_fmt(v)}")
    return 0
