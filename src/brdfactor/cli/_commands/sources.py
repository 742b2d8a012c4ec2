"""``brdfactor sources``: the listing (the arguments: :mod:`brdfactor.cli.sources`)."""
from __future__ import annotations

import json

from ...registry import formats, models, presets


def run(args) -> int:
    fm, ms, ps = formats(), models(), presets()
    if args.json:
        print(json.dumps({
            "formats": {k: {"description": f.description, "extensions": list(f.extensions),
                            "reference": f.reference,
                            "options": {n: {"values": list(o.values), "default": o.default, "help": o.help}
                                        for n, o in (f.options or {}).items()}} for k, f in fm.items()},
            "models": {k: {"reference": c.reference,
                           "params": {p.name: {"default": p.default, "range": [p.lo, p.hi], "doc": p.doc}
                                      for p in c.PARAMS}} for k, c in ms.items()},
            "presets": {k: {"model": v[0], "params": v[1], "description": v[2] if len(v) > 2 else ""}
                        for k, v in ps.items()},
        }, indent=2, default=str))
        return 0
    print("File formats (detected by content; PATH#MEMBER picks a member; "
          "PATH?option=value,... sets reader options):")
    for k, f in sorted(fm.items()):
        ext = ", ".join(f.extensions)
        print(f"  {k:13s} {f.description}" + (f"  [{ext}]" if ext else ""))
        for n, o in (f.options or {}).items():
            print(f"  {'':13s}   ?{n}={'|'.join(o.values)} (default {o.default}): {o.help}")
    print("\nAnalytic models (spec: MODEL:param=value,...; RGB values as r/g/b):")
    for k, c in sorted(ms.items()):
        print("  " + c.describe().replace("\n", "\n  "))
    if ps:
        print("\nPresets (spec: NAME or NAME:param=value to override):")
        for k, v in sorted(ps.items()):
            desc = v[2] if len(v) > 2 else ""
            params = ",".join(f"{a}={b}" for a, b in v[1].items())
            print(f"  {k:10s} = {v[0]}:{params}" + (f"  ({desc})" if desc else ""))
    return 0
