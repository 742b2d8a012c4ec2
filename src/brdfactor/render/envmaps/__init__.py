"""Environment maps for image-based lighting (issue 11): equirectangular HDR radiance.

* :class:`EnvMap` (:mod:`.envmap`): the map, its direction convention (y up; written
  once, in :mod:`.envmap`), bilinear lookups, rotation about +y, intensity scale, texel
  directions and solid angles, mean radiance and irradiance by quadrature.
* :mod:`.hdrio`: reading and writing linear HDR images, Radiance ``.hdr``, OpenEXR
  ``.exr`` (the ``OpenEXR`` package, in the ``render`` extra) and ``.pfm``.
* :mod:`.builtin`: the built-in environments ``white``, ``sky`` and ``studio``
  (:data:`ENVIRONMENTS`).

:func:`get_envmap` resolves a spec: an :class:`EnvMap`, a built-in name or a file path
(``.hdr``, ``.exr``, ``.pfm``; the format told by the content), optionally followed by
options after ``?``: ``rotate=DEG`` (about +y, see :meth:`EnvMap.rotated`),
``intensity=X`` (a radiance scale) and, for a built-in only, ``height=N`` (rows of the
rasterised map). ``sky?rotate=90,intensity=2``, ``../shared/data/envmaps/venice_sunset_1k.hdr?rotate=180``.
The same options may be keyword arguments (``get_envmap("sky", rotate=90)``); giving
one both ways is an error.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..._io import path_exists
from ...registry import parse_key_values
from ...errors import FileFormatError, InputError, SpecError, unknown_choice
from .builtin import ENVIRONMENTS, BuiltinEnv
from .envmap import EnvMap, direction_to_uv, rotation_y, uv_to_direction
from .hdrio import RGBE_PRECISION, SUFFIXES, read_linear_image, write_linear_image

__all__ = ["EnvMap", "get_envmap", "read_envmap", "envmap_names", "ENVIRONMENTS", "BuiltinEnv",
           "read_linear_image", "write_linear_image", "direction_to_uv", "uv_to_direction",
           "rotation_y", "RGBE_PRECISION", "SUFFIXES", "OPTIONS"]

#: the options of an environment spec, name -> meaning
OPTIONS = {"rotate": "degrees about the up axis (+y)", "intensity": "radiance scale (>= 0)",
           "height": "rows of a built-in map (2..4096)"}


def read_envmap(path: str | os.PathLike) -> EnvMap:
    """An :class:`EnvMap` from an equirectangular ``.hdr``, ``.exr`` or ``.pfm`` file.

    Raises
    ------
    FileFormatError
        A damaged or truncated file, or an image that is not a 2:1 latitude–longitude map.
    """
    image = read_linear_image(path)
    h, w = image.shape[:2]
    if h < 2 or w != 2 * h:
        raise FileFormatError(path, f"is {w}x{h}, not an equirectangular environment map "
                                    "(width = 2 x height)")
    return EnvMap(image, name=Path(path).name)


def envmap_names() -> list:
    """The built-in environment names."""
    return list(ENVIRONMENTS)


def _parse_options(spec: str, text: str) -> dict:
    options = parse_key_values(text, "environment spec", spec, "option=value")
    for k in options:
        if k not in OPTIONS:
            raise unknown_choice("environment option", k, OPTIONS)
    return options


def _number(spec: str, key: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SpecError(f"environment spec {spec!r}: {key} must be a number, got {value!r}") from None
    if not np.isfinite(x) or (key == "intensity" and x < 0):
        raise SpecError(f"environment spec {spec!r}: {key} must be finite{' and >= 0' if key == 'intensity' else ''}, "
                        f"got {value!r}")
    return x


def _split(text: str) -> tuple:
    """``(name or path, options text)``; a path that exists as given keeps its ``?``."""
    if "?" in text and not path_exists(Path(text)):
        base, _, rest = text.rpartition("?")
        return base, rest
    return text, ""


def get_envmap(spec, *, rotate: float | None = None, intensity: float | None = None,
               height: int | None = None) -> EnvMap:
    """An :class:`EnvMap` from a spec (see the module docstring) or an :class:`EnvMap`.

    Raises
    ------
    SpecError
        An unknown name (the valid ones are listed), a bad or repeated option.
    FileFormatError
        A file that cannot be used.
    """
    given = {k: v for k, v in (("rotate", rotate), ("intensity", intensity), ("height", height)) if v is not None}
    if isinstance(spec, EnvMap):
        env, text, options = spec, repr(spec), {}
    else:
        text = os.fspath(spec).strip()
        if not text:
            raise SpecError("empty environment spec; give an .hdr/.exr/.pfm file or one of: "
                            + ", ".join(envmap_names()))
        base, rest = _split(text)
        options = _parse_options(text, rest)
        env = None
    twice = sorted(set(options) & set(given))
    if twice:
        raise SpecError(f"environment spec {text!r}: {', '.join(twice)} given in the spec and as an argument")
    options.update(given)
    if env is None:
        env = _resolve(text, base, options)
    elif "height" in options:
        raise SpecError("height applies to built-in environments only")
    if "rotate" in options:
        env = env.rotated(_number(text, "rotate", options["rotate"]))
    if "intensity" in options:
        env = env.scaled(_number(text, "intensity", options["intensity"]))
    return env


def _resolve(text: str, base: str, options: dict) -> EnvMap:
    path = Path(base)
    if base in ENVIRONMENTS and not path_exists(path):
        height = options.get("height")
        if height is not None:
            h = _number(text, "height", height)
            if h != int(h):
                raise SpecError(f"environment spec {text!r}: height must be an integer, got {height!r}")
            height = int(h)
        try:
            return ENVIRONMENTS[base].build(height)
        except InputError as exc:
            raise SpecError(str(exc)) from None
    if "height" in options:
        raise SpecError(f"environment spec {text!r}: height applies to built-in environments only")
    if path_exists(path) or path.suffix.lower() in SUFFIXES:
        return read_envmap(path)
    shown = base if len(base) <= 80 else base[:77] + "..."
    raise unknown_choice("environment", shown, envmap_names() + ["<path to .hdr/.exr/.pfm>"])
