"""Hemisphere maps: unit direction <-> texture coordinates (s, t) in [0, 1]².

Every module of this package that lists classes in ``MAPS`` registers them in
:data:`MAPS` (a :class:`~brdfactor.base.registry.Registry`, name -> class); select one
with :func:`get_map` (``"parabolic"``, ``"orthographic"``, ``"concentric"``, the 1-D ``"polar"`` and
``"polar_sqrt"``, or a spec
with parameters, ``"parabolic:shrink=1"``). A new map is one new module here: a
:class:`HemisphereMap` subclass with its Python map and its shader twins
(see :mod:`.base`).

>>> get_map("parabolic").forward([[0.0, 0.0, 1.0]])
array([[0.5, 0.5]])
"""
from __future__ import annotations

from ...base.registry import Registry
from ...errors import SpecError
from .base import HemisphereMap
from .concentric import ConcentricMap
from .orthographic import OrthographicMap
from .parabolic import ParabolicMap
from .polar import PolarMap, PolarSqrtMap

#: name -> map class, discovered from the modules of this package
MAPS = Registry("map", discover=(__name__, "MAPS"),
                describe=lambda cls: (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else "")


def get_map(spec) -> HemisphereMap:
    """A map from its name (``"parabolic"``), its spec (``"parabolic:shrink=1"``), or a map."""
    if isinstance(spec, HemisphereMap):
        return spec
    name, _, rest = str(spec).partition(":")
    cls = MAPS[name]
    kw = {}
    for item in filter(None, rest.split(",")):
        k, _, v = item.partition("=")
        try:
            kw[k.strip()] = float(v)
        except ValueError:
            raise SpecError(f"map spec {spec!r}: {k.strip()} must be a number, got {v!r}") from None
    try:
        return cls(**kw)
    except TypeError:
        raise SpecError(f"map spec {spec!r}: unknown parameter (a {name} map takes shrink)") from None


__all__ = ["HemisphereMap", "ParabolicMap", "OrthographicMap", "ConcentricMap", "PolarMap", "PolarSqrtMap", "MAPS", "get_map"]
