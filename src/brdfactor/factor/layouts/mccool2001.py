"""Layouts of McCool, Ang & Ahmad 2001: products of textures read at ωi, h and ωo.

``pqp`` is the paper's reciprocal three-factor form (one texture p read twice); the
others generalise it as the paper's §3 allows: separate maps for ωi and ωo (``pqr``),
a fourth factor at the Rusinkiewicz difference vector (``pqpd``; ``pqrd`` with separate
maps at ωi and ωo), and the separable
two-factor ``pp``.
"""
from __future__ import annotations

from ..layout import Layout

LAYOUTS = (
    Layout("pqp", (("wi", 0), ("h", 1), ("wo", 0)), ("p", "q"),
           "p(ωi)·q(h)·p(ωo): the 2001 paper's reciprocal layout (default)"),
    Layout("pqr", (("wi", 0), ("h", 1), ("wo", 2)), ("p", "q", "r"),
           "p(ωi)·q(h)·r(ωo): separate maps, for non-reciprocal data"),
    Layout("pqpd", (("wi", 0), ("h", 1), ("wo", 0), ("d", 2)), ("p", "q", "r"),
           "p(ωi)·q(h)·p(ωo)·r(d): four factors, three maps"),
    Layout("pqrd", (("wi", 0), ("h", 1), ("wo", 2), ("d", 3)), ("p", "q", "r", "s"),
           "p(ωi)·q(h)·r(ωo)·s(d): four factors, four maps, for non-reciprocal data"),
    Layout("pp", (("wi", 0), ("wo", 0)), ("p",), "p(ωi)·p(ωo): separable, reciprocal"),
)
