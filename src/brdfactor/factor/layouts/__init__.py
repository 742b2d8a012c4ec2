"""The registered factor layouts (:class:`~brdfactor.factor.layout.Layout`).

Every module of this package that lists layouts in ``LAYOUTS`` registers them in
:data:`LAYOUTS`; a new layout is one new module here. Built in:

``pqp``   p(ωi)·q(h)·p(ωo) — the 2001 paper's reciprocal layout (default);
``pqr``   p(ωi)·q(h)·r(ωo) — separate maps, for non-reciprocal data;
``pqpd``  p(ωi)·q(h)·p(ωo)·r(d) — four factors, three maps;
``pp``    p(ωi)·p(ωo) — a separable, reciprocal two-factor model;
``hd``    q(h)·r(d) — half/difference factorization (Rusinkiewicz 1998 coordinates).

>>> get_layout("pqp").factors
(('wi', 0), ('h', 1), ('wo', 0))
"""
from __future__ import annotations

from ...base.registry import Registry
from ..layout import Layout

#: name -> :class:`Layout`, discovered from the modules of this package
LAYOUTS = Registry("layout", discover=(__name__, "LAYOUTS"))


def get_layout(spec) -> Layout:
    """A layout by name (see :data:`LAYOUTS`) or a :class:`Layout` itself."""
    if isinstance(spec, Layout):
        return spec
    return LAYOUTS[spec]


__all__ = ["LAYOUTS", "Layout", "get_layout"]
