"""Plain JSON data from the numbers brdfactor produces (one helper for every writer).

>>> import numpy as np
>>> to_jsonable({"a": np.float64(1.5), "b": (np.arange(2), float("inf")), 3: None})
{'a': 1.5, 'b': [[0, 1], 'Infinity'], '3': None}
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

from .errors import FileFormatError


def to_jsonable(obj):
    """*obj* as plain JSON data: dict keys as str, tuples and arrays as lists, numpy
    scalars as Python numbers, non-finite floats as ``"NaN"``, ``"Infinity"``,
    ``"-Infinity"`` (strict JSON has no such numbers), paths as str, anything else by ``str``."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if hasattr(obj, "tolist") and hasattr(obj, "dtype"):  # numpy arrays and scalars
        return to_jsonable(obj.tolist())
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    if isinstance(obj, float):
        if math.isfinite(obj):
            return obj
        return "NaN" if math.isnan(obj) else ("Infinity" if obj > 0 else "-Infinity")
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)


#: the largest JSON file read whole (a storage sweep or a batch record is a few MB at most)
JSON_MAX_BYTES = 64 << 20


def read_json_file(path):
    """The JSON value in the file at *path*; FileFormatError naming the file when it cannot
    be read, is over :data:`JSON_MAX_BYTES`, or is not UTF-8 JSON (NaN/Infinity refused)."""
    path = Path(path)
    try:
        if not path.is_file():
            raise FileFormatError(path, "no such file" if not path.exists() else "not a regular file")
        if path.stat().st_size > JSON_MAX_BYTES:
            raise FileFormatError(path, f"larger than {JSON_MAX_BYTES >> 20} MB")
        text = path.read_text("utf-8")
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise FileFormatError(path, "not UTF-8 text") from None

    def no_constants(name):
        raise ValueError(f"{name} is not JSON")

    try:
        return json.loads(text, parse_constant=no_constants)
    except ValueError as exc:
        raise FileFormatError(path, f"not valid JSON ({exc})") from None
