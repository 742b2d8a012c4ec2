"""Plain JSON data from the numbers brdfactor produces (one helper for every writer).

>>> import numpy as np
>>> to_jsonable({"a": np.float64(1.5), "b": (np.arange(2), float("inf")), 3: None})
{'a': 1.5, 'b': [[0, 1], 'Infinity'], '3': None}
"""
from __future__ import annotations

import math
import os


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
