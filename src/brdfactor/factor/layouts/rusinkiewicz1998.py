"""The half/difference layout in Rusinkiewicz's (1998) coordinates: q(h)·r(d).

h is the half vector and d the light direction in the frame of h (the Rusinkiewicz
difference vector); a product of one texture of each is the two-factor form that
fits isotropic measured BRDFs (MERL, CURET) best among the layouts here.
"""
from __future__ import annotations

from ..layout import Layout

LAYOUTS = (
    Layout("hd", (("h", 0), ("d", 1)), ("q", "r"), "q(h)·r(d): half/difference factorization"),
)
