"""The registered factor layouts (:class:`~brdfactor.factor.layout.Layout`).

Every module of this package that lists layouts in ``LAYOUTS`` registers them in
:data:`LAYOUTS`; a new layout is one new module here. Built in:

``pqp``   p(ωi)·q(h)·p(ωo) — the 2001 paper's reciprocal layout (default);
``pqr``   p(ωi)·q(h)·r(ωo) — separate maps, for non-reciprocal data;
``pqpd``  p(ωi)·q(h)·p(ωo)·r(d) — four factors, three maps;
``pqrd``  p(ωi)·q(h)·r(ωo)·s(d) — four factors, four maps, for non-reciprocal data;
``pp``    p(ωi)·p(ωo) — a separable, reciprocal two-factor model;
``hd``    q(h)·r(d) — half/difference factorization (Rusinkiewicz 1998 coordinates).

A spec ``A+B(+C)`` of registered layouts is their sum of products
(:func:`~brdfactor.factor.layout.sum_layout`): ``"pqpd+pqpd"`` has two terms of four factors.

>>> get_layout("pqp").factors
(('wi', 0), ('h', 1), ('wo', 0))
"""
from __future__ import annotations

from ...base.registry import Registry
from ...errors import SpecError
from ..layout import Layout, sum_layout

#: name -> :class:`Layout`, discovered from the modules of this package
LAYOUTS = Registry("layout", discover=(__name__, "LAYOUTS"))


#: most terms of a sum layout (the renderer's material uniform holds this many α)
MAX_TERMS = 3


def get_layout(spec) -> Layout:
    """A layout by name (see :data:`LAYOUTS`), a sum ``"A+B"`` of registered layouts (at most
    :data:`MAX_TERMS` terms), or a :class:`Layout` itself."""
    if isinstance(spec, Layout):
        return spec
    if isinstance(spec, str) and "+" in spec:
        parts = [p.strip() for p in spec.split("+")]
        if len(parts) > MAX_TERMS:
            raise SpecError(f"layout {spec!r}: at most {MAX_TERMS} terms in a sum, got {len(parts)}")
        return sum_layout([LAYOUTS[p] for p in parts], name="+".join(parts))
    return LAYOUTS[spec]


__all__ = ["LAYOUTS", "Layout", "get_layout", "sum_layout", "MAX_TERMS"]
