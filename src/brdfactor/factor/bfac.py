r"""brdfactor's factor file (``.bfac``): the format, and the writer.

The reader (:func:`brdfactor.factor.io.load`) validates everything this module writes.

The ``.bfac`` format, versions 1 and 2
--------------------------------------
One file holds one :class:`~brdfactor.factor.model.FactoredBRDF` exactly (float64
textures are kept bit for bit). All integers are little-endian::

    offset  size  field
    0       10    magic  b"BRDFACTOR\0"
    10      2     uint16 format version (1, or 2 for a model with kd or several terms)
    12      2     uint16 flags (0; reserved, must be 0)
    14      4     uint32 L, length of the header in bytes (at most 16 MiB)
    18      4     uint32 CRC-32 (zlib.crc32) of the header bytes
    22      L     header: a UTF-8 JSON object (below)
    22+L    ...   the texture payloads, back to back in header order; the file
                  ends exactly after the last one

Header keys (all required but "created_by"; unknown keys are ignored, for forward
compatibility)::

    "format":   "brdfactor.factor"
    "version":  1 or 2                 (equal to the binary version field)
    "name":     str                    the model's name
    "layout":   {"name": str, "factors": [[projection, texture index], ...],
                 "texture_names": [str, ...]}          (Layout.to_dict)
    "maps":     [map spec, ...]        one per texture, e.g. "parabolic:shrink=0.875"
    "alpha":    [R, G, B]              finite, > 0 (JSON numbers, exact repr); version 2:
                [[R, G, B], ...]       one per term of the layout (its "terms" list, Layout.to_dict)
    "kd":       [R, G, B]              version 2 only: the additive diffuse term, finite, >= 0
    "interpolation": "linear" | "log"  optional (absent: "linear"), FactoredBRDF.interpolation
    "textures": [{"name": str, "shape": [H, W, 3],
                  "dtype": "<f8" | "<f4", "encoding": "raw" | "zlib",
                  "nbytes": payload bytes, "crc32": CRC-32 of the payload}, ...]
    "meta":     {...}                  provenance / diagnostics (JSON object)
    "created_by": str                  optional, informative only

A payload is the C-order ``(H, W, 3)`` array (row = t, column = s, as everywhere in
brdfactor) as bytes of ``dtype``, zlib-compressed when ``encoding`` is ``"zlib"``.
Texels must be finite and >= 0, α finite and > 0; 1 <= H, W <= 16384 and at most
1 GiB of decoded texels per texture. ``meta`` is stored as JSON:
numpy values become numbers/lists, tuples lists, non-finite floats the strings
"NaN"/"Infinity"/"-Infinity", other objects their ``str()``.

:func:`brdfactor.factor.io.load` validates all of it (magic, version, flags, header CRC and schema,
shapes against sizes, payload CRCs, finiteness, signs, exact file length) and
raises :class:`~brdfactor.errors.FileFormatError` naming the problem; :func:`save`
validates before writing and writes atomically, so a refused model leaves no file.
"""
from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import numpy as np

from .._io import write_bytes_atomic
from .._json import to_jsonable
from .._version import __version__
from ..errors import InputError

MAGIC = b"BRDFACTOR\0"
#: the version written for a plain product (every file brdfactor 0.2 wrote)
VERSION = 1
#: the version written for a model with an additive kd or a sum of products: a version-1
#: reader would ignore the unknown "kd" key and read a different model, so it must refuse it
VERSION_SUM = 2
#: the versions this brdfactor reads
VERSIONS = (VERSION, VERSION_SUM)
SUFFIX = ".bfac"
PREFIX = struct.Struct("<10sHHII")
MAX_HEADER = 16 << 20
MAX_SIDE = 1 << 14
MAX_TEXTURE_BYTES = 1 << 30
DTYPES = {"<f8": np.dtype("<f8"), "<f4": np.dtype("<f4")}
#: encodings of a texture payload
PAYLOAD_ENCODINGS = ("raw", "zlib")


# --------------------------------------------------------------------------- save
def check_model(fac) -> None:
    # duck-typed: this module is below the model (FactoredBRDF.save calls it)
    if not all(hasattr(fac, a) for a in ("textures", "alphas", "kd", "layout", "maps", "interpolation", "meta")):
        raise InputError(f"expected a FactoredBRDF, got {type(fac).__name__}")
    if getattr(fac, "specular_weight", 0.0):
        raise InputError("this model adds an extra specular term, which a factor file cannot hold; "
                         "set specular_weight = 0 to save the product alone")
    a = fac.alphas
    if a.shape != (fac.layout.n_terms, 3) or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InputError(f"alpha must be 3 finite positive numbers per term, got {a.tolist()}")
    if fac.kd.shape != (3,) or not np.all(np.isfinite(fac.kd)) or np.any(fac.kd < 0):
        raise InputError(f"kd must be 3 finite numbers >= 0, got {fac.kd.tolist()}")
    for k, t in enumerate(fac.textures):
        if t.ndim != 3 or t.shape[2] != 3 or min(t.shape[:2]) < 1 or max(t.shape[:2]) > MAX_SIDE:
            raise InputError(f"texture {k} has unsupported shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise InputError(f"texture {k} has {int((~np.isfinite(t)).sum())} non-finite texels")
        if np.any(t < 0):
            raise InputError(f"texture {k} has {int((t < 0).sum())} negative texels")


def to_bytes(fac, *, dtype: str = "float64", compress: bool = False) -> bytes:
    """The ``.bfac`` bytes of *fac* (validated first; see the module docstring)."""
    check_model(fac)
    code = {"float64": "<f8", "float32": "<f4", "<f8": "<f8", "<f4": "<f4"}.get(str(dtype))
    if code is None:
        raise InputError(f"dtype must be 'float64' or 'float32', got {dtype!r}")
    if code == "<f4":
        for k, t in enumerate(fac.textures):
            if np.any(np.abs(t) > np.finfo(np.float32).max):
                raise InputError(f"texture {k} overflows float32")
    payloads, entries = [], []
    names = fac.layout.texture_names
    for k, t in enumerate(fac.textures):
        raw = np.ascontiguousarray(t, dtype=DTYPES[code]).tobytes()
        data = zlib.compress(raw, 6) if compress else raw
        payloads.append(data)
        entries.append({"name": names[k], "shape": list(t.shape), "dtype": code,
                        "encoding": "zlib" if compress else "raw", "nbytes": len(data),
                        "crc32": zlib.crc32(data)})
    version = VERSION_SUM if (fac.has_kd or fac.layout.n_terms > 1) else VERSION
    header = {
        "format": "brdfactor.factor", "version": version, "name": str(fac.name),
        "layout": fac.layout.to_dict(), "maps": [m.spec() for m in fac.maps],
        "alpha": ([[float(a) for a in row] for row in fac.alphas] if version == VERSION_SUM
                  else [float(a) for a in fac.alphas[0]]),
        "interpolation": fac.interpolation, "textures": entries,
        "meta": to_jsonable(fac.meta), "created_by": f"brdfactor {__version__}",
    }
    if version == VERSION_SUM:
        header["kd"] = [float(k) for k in fac.kd]
    hb = json.dumps(header, allow_nan=False, sort_keys=False, indent=None).encode("utf-8")
    if len(hb) > MAX_HEADER:
        raise InputError(f"header of {len(hb)} bytes is too large (meta too big?)")
    return PREFIX.pack(MAGIC, version, 0, len(hb), zlib.crc32(hb)) + hb + b"".join(payloads)


def save(fac, path, *, dtype: str = "float64", compress: bool = False) -> Path:
    """Write *fac* to a ``.bfac`` file at *path*, atomically.

    Parameters
    ----------
    fac : FactoredBRDF
    path : str or os.PathLike
        Output file (conventionally ``*.bfac``).
    dtype : {"float64", "float32"}
        Texel storage; float64 (default) round-trips exactly.
    compress : bool
        zlib-compress the texture payloads.

    Raises
    ------
    InputError
        Non-finite or negative texels, non-positive α (nothing is written).
    """
    data = to_bytes(fac, dtype=dtype, compress=compress)
    write_bytes_atomic(path, data)
    return Path(path)


