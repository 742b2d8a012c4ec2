r"""Reading brdfactor's factor file (``.bfac``; the format: :mod:`brdfactor.factor.bfac`),
and export to the 2001 database layout.

:func:`load` validates a whole file (magic, version, flags, header CRC and schema,
shapes against sizes, payload CRCs, finiteness, signs, exact file length) and raises
:class:`~brdfactor.errors.FileFormatError` naming the problem; :func:`save` (from
:mod:`.bfac`) validates before writing and writes atomically, so a refused model
leaves no file.
"""
from __future__ import annotations

import io as _pyio
import json
import zlib
from pathlib import Path

import numpy as np

from .._io import write_bytes_atomic
from ..errors import BRDFactorError, FileFormatError, InputError
from .bfac import (DTYPES, MAGIC, check_model, MAX_HEADER, MAX_SIDE, MAX_TEXTURE_BYTES, PAYLOAD_ENCODINGS, PREFIX, SUFFIX,
                   VERSION, VERSIONS, save, to_bytes)
from .layout import Layout
from .layouts import LAYOUTS
from .maps import ParabolicMap, get_map
from .model import FactoredBRDF

__all__ = ["load", "from_bytes", "save", "to_bytes", "check_2001", "export_2001", "MAGIC", "VERSION", "SUFFIX"]


# --------------------------------------------------------------------------- load
def _require(cond, path, problem):
    if not cond:
        raise FileFormatError(path, problem)


def from_bytes(data: bytes, path="<bytes>") -> FactoredBRDF:
    """Parse ``.bfac`` bytes (see :func:`load`)."""
    n = len(data)
    _require(n >= PREFIX.size, path, f"too short for a factor file ({n} bytes)")
    magic, version, flags, hlen, hcrc = PREFIX.unpack_from(data, 0)
    _require(magic == MAGIC, path, "not a brdfactor factor file (bad magic)")
    _require(version in VERSIONS, path, f"unsupported factor-file version {version} "
                                        f"(this brdfactor reads versions {', '.join(map(str, VERSIONS))})")
    _require(flags == 0, path, f"unknown flags {flags:#06x} (expected 0)")
    _require(hlen <= MAX_HEADER, path, f"header length {hlen} is implausible")
    _require(PREFIX.size + hlen <= n, path, f"truncated: header needs {hlen} bytes, "
                                             f"{n - PREFIX.size} present")
    hb = data[PREFIX.size:PREFIX.size + hlen]
    _require(zlib.crc32(hb) == hcrc, path, "header checksum mismatch (file damaged)")
    try:
        hdr = json.loads(hb.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise FileFormatError(path, f"header is not valid JSON ({type(exc).__name__}: {exc})") from None
    try:
        return _from_header(hdr, data, PREFIX.size + hlen, path, version)
    except FileFormatError:
        raise
    except (BRDFactorError, KeyError, TypeError, ValueError, IndexError, AttributeError,
            OverflowError, zlib.error) as exc:
        raise FileFormatError(path, f"invalid header or data ({type(exc).__name__}: {exc})") from None


def _numbers(x, n: int) -> bool:
    return (isinstance(x, list) and len(x) == n
            and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in x))


def _alpha_kd(hdr, layout, version, path):
    """α ``(K, 3)`` and kd ``(3,)`` of a header: version 1 a single α, version 2 one per term and kd."""
    alpha = hdr["alpha"]
    if version == VERSION:
        _require(layout.n_terms == 1, path, "a sum of products needs a version-2 file")
        _require(_numbers(alpha, 3), path, "alpha must be 3 numbers")
        alpha, kd = [alpha], [0.0, 0.0, 0.0]
    else:
        k = layout.n_terms
        _require(isinstance(alpha, list) and len(alpha) == k and all(_numbers(a, 3) for a in alpha), path,
                 f"alpha must be {k} lists of 3 numbers (one per term)")
        kd = hdr.get("kd")
        _require(_numbers(kd, 3), path, "kd must be 3 numbers")
    alpha, kd = np.array(alpha, dtype=np.float64), np.array(kd, dtype=np.float64)
    _require(np.all(np.isfinite(alpha)) and np.all(alpha > 0), path,
             f"alpha must be finite and positive, got {alpha.tolist()}")
    _require(np.all(np.isfinite(kd)) and np.all(kd >= 0), path, f"kd must be finite and >= 0, got {kd.tolist()}")
    return (alpha[0] if version == VERSION else alpha), kd


def _from_header(hdr, data, pos, path, version=1) -> FactoredBRDF:
    _require(isinstance(hdr, dict), path, "header is not a JSON object")
    for key in ("format", "version", "name", "layout", "maps", "alpha", "textures", "meta"):
        _require(key in hdr, path, f"header lacks {key!r}")
    _require(hdr["format"] == "brdfactor.factor", path, f"header format is {hdr['format']!r}")
    _require(hdr["version"] == version, path, f"header version {hdr['version']!r} disagrees "
                                              f"with the file version {version}")
    _require(isinstance(hdr["name"], str), path, "name is not a string")
    _require(isinstance(hdr["layout"], dict), path, "layout is not an object")
    layout = Layout.from_dict(hdr["layout"])
    nt = layout.n_textures
    maps, texs, meta = hdr["maps"], hdr["textures"], hdr["meta"]
    _require(isinstance(maps, list) and len(maps) == nt and all(isinstance(m, str) for m in maps),
             path, f"maps must be {nt} map specs")
    maps = [get_map(m) for m in maps]
    alpha, kd = _alpha_kd(hdr, layout, version, path)
    _require(isinstance(meta, dict), path, "meta is not an object")
    _require(isinstance(texs, list) and len(texs) == nt, path,
             f"layout {layout.name} needs {nt} textures, header lists "
             f"{len(texs) if isinstance(texs, list) else 'none'}")
    textures = []
    for k, e in enumerate(texs):
        where = f"texture {k}"
        _require(isinstance(e, dict), path, f"{where}: entry is not an object")
        shape, code, enc = e.get("shape"), e.get("dtype"), e.get("encoding")
        nbytes, crc = e.get("nbytes"), e.get("crc32")
        _require(isinstance(shape, list) and len(shape) == 3
                 and all(isinstance(s, int) and not isinstance(s, bool) for s in shape)
                 and 1 <= shape[0] <= MAX_SIDE and 1 <= shape[1] <= MAX_SIDE and shape[2] == 3,
                 path, f"{where}: shape must be [H, W, 3] with 1 <= H, W <= {MAX_SIDE}, got {shape!r}")
        _require(code in DTYPES, path, f"{where}: dtype {code!r} is not one of {sorted(DTYPES)}")
        _require(enc in PAYLOAD_ENCODINGS, path, f"{where}: encoding {enc!r} is not one of {PAYLOAD_ENCODINGS}")
        _require(isinstance(nbytes, int) and nbytes >= 0 and isinstance(crc, int), path,
                 f"{where}: nbytes / crc32 missing or not integers")
        _require(pos + nbytes <= len(data), path,
                 f"truncated: {where} needs {nbytes} bytes at offset {pos}, file has {len(data)}")
        payload = data[pos:pos + nbytes]
        pos += nbytes
        _require(zlib.crc32(payload) == crc, path, f"{where}: checksum mismatch (file damaged)")
        dt = DTYPES[code]
        want = shape[0] * shape[1] * 3 * dt.itemsize
        _require(want <= MAX_TEXTURE_BYTES, path, f"{where}: {want} bytes is implausibly large")
        if enc == "zlib":
            dec = zlib.decompressobj()
            raw = dec.decompress(payload, want)
            _require(dec.eof and not dec.unconsumed_tail and len(raw) == want, path,
                     f"{where}: compressed payload does not decode to {want} bytes")
        else:
            raw = payload
            _require(len(raw) == want, path, f"{where}: {len(raw)} bytes for shape {shape} "
                                             f"of {code} (expected {want})")
        t = np.frombuffer(raw, dtype=dt).reshape(shape).astype(np.float64)
        _require(np.all(np.isfinite(t)), path, f"{where}: {int((~np.isfinite(t)).sum())} "
                                               "non-finite texels")
        _require(np.all(t >= 0), path, f"{where}: {int((t < 0).sum())} negative texels")
        textures.append(t)
    _require(pos == len(data), path, f"{len(data) - pos} unexpected trailing bytes after the textures")
    interp = hdr.get("interpolation", "linear")  # absent in files of brdfactor 0.1: linear
    _require(interp in ("linear", "log"), path, f"interpolation must be 'linear' or 'log', got {interp!r}")
    return FactoredBRDF(textures, alpha, layout=layout, maps=maps, meta=meta, name=hdr["name"],
                        interpolation=interp, kd=kd)


def load(path) -> FactoredBRDF:
    """Read a ``.bfac`` file, validating it whole (see the module docstring).

    Raises
    ------
    FileFormatError
        Naming the file and what is wrong with it.
    """
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(path, "no such file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror})") from None
    return from_bytes(data, path)


# --------------------------------------------------------------------------- 2001 export
def check_2001(fac: FactoredBRDF) -> None:
    """Raise InputError unless *fac* fits the 2001 database layout
    (layout pqp, parabolic maps with shrink 7/8, square textures of one size,
    no extra term)."""
    check_model(fac)
    if fac.interpolation != "linear":
        raise InputError("the 2001 database is rendered with linear texture lookups; this model uses "
                         f"{fac.interpolation!r} interpolation (fit it with interpolation='linear')")
    if fac.layout.to_dict()["factors"] != LAYOUTS["pqp"].to_dict()["factors"]:
        raise InputError(f"the 2001 database holds p·q·p models only; this one has layout "
                         f"{fac.layout.name!r}")
    for k, m in enumerate(fac.maps):
        if m != ParabolicMap():
            raise InputError(f"the 2001 database uses parabolic maps with shrink 7/8; texture {k} "
                             f"uses {m.spec()}")
    for k, t in enumerate(fac.textures):
        if t.shape != fac.textures[0].shape or t.shape[0] != t.shape[1]:
            raise InputError(f"the 2001 database maps are square and of one size; texture {k} is "
                             f"{t.shape[1]}×{t.shape[0]}, texture 0 "
                             f"{fac.textures[0].shape[1]}×{fac.textures[0].shape[0]}")


def _png_bytes(tex8: np.ndarray) -> bytes:
    from PIL import Image

    buf = _pyio.BytesIO()
    Image.fromarray(np.ascontiguousarray(tex8)).save(buf, format="PNG")
    return buf.getvalue()


def export_2001(fac: FactoredBRDF, directory, name: str) -> list:
    r"""Write *fac* in the 2001 database layout: ``NAME.txt``, ``NAME_0.png`` (p),
    ``NAME_1.png`` (q), 8-bit as the database stores them.

    Each texture is divided by its maximum (if above 1), the scales folded into α
    (p twice, q once: the product is unchanged), then stored as
    ``round(255·x)`` with a floor of 1 (so the model stays positive).
    :func:`brdfactor.formats.shmedia2001.open_txt` reads the result back; it equals
    ``fac.eval(..., quantize=8)`` wherever no texel hit the floor.

    Returns
    -------
    list of Path
        The files written (the ``.txt`` last). Everything is validated and encoded
        before the first write; each file is written atomically.

    Raises
    ------
    InputError
        Not a linear-interpolation p·q·p / parabolic-7/8 model (the database renders
        linear lookups), or a bad *name*.
    """
    check_2001(fac)
    if (not isinstance(name, str) or not name or name in (".", "..")
            or any(c in name for c in "/\\\0\n\r")):
        raise InputError(f"name must be a plain file name, got {name!r}")
    directory = Path(directory)
    alpha = fac.alpha.copy()
    stored = []
    for k, t in enumerate(fac.textures):
        m = float(t.max())
        if m <= 0:
            raise InputError(f"texture {k} is all zero")
        if m > 1.0:
            t = t / m
            alpha *= m ** (2 if k == 0 else 1)
        stored.append(np.clip(np.round(t * 255.0), 1, 255).astype(np.uint8))
    line4 = fac.meta.get("line4")
    line4 = 1.0 if not isinstance(line4, (int, float)) or isinstance(line4, bool) else float(line4)
    title = " ".join(str(fac.name).split()) or name
    a_r, a_g, a_b = (repr(float(a)) for a in alpha)
    txt = f"{title}\n0\n{a_r} {a_g} {a_b}\n{line4!r}\n"
    files = [(directory / f"{name}_{k}.png", _png_bytes(s)) for k, s in enumerate(stored)]
    files.append((directory / f"{name}.txt", txt.encode("utf-8")))
    for p, data in files:
        write_bytes_atomic(p, data)
    return [p for p, _ in files]
