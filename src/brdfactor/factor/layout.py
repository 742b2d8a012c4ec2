r"""Factor layouts: which texture each factor reads, at which projection of (ωi, ωo).

A layout is a list of factors :math:`(\pi_j, t(j))`; the model is

.. math:: f(\omega_i, \omega_o) \approx \alpha \prod_j T_{t(j)}\big(m_{t(j)}(\pi_j(\omega_i, \omega_o))\big)

with :math:`m_t` the hemisphere map of texture *t*. Projections:

``wi``  the light direction :math:`\omega_i`;
``wo``  the view direction :math:`\omega_o`;
``h``   the half vector :math:`h = (\omega_i + \omega_o)/\|\omega_i + \omega_o\|`;
``d``   the Rusinkiewicz difference vector (:math:`\omega_i` in the frame of h).

This module is the interface; the layouts themselves are registered in
:data:`brdfactor.factor.layouts.LAYOUTS` (one module per family, by discovery).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..directions.rusinkiewicz import difference_vector
from ..directions.spherical import half_vector
from ..errors import InputError, unknown_choice

PROJECTIONS = ("wi", "wo", "h", "d")


def project(name: str, wi: np.ndarray, wo: np.ndarray, h: np.ndarray | None = None) -> np.ndarray:
    """The direction that projection *name* takes from each pair; ``(N, 3)``."""
    if name == "wi":
        return wi
    if name == "wo":
        return wo
    if name == "h":
        return half_vector(wi, wo) if h is None else h
    if name == "d":
        return difference_vector(wi, wo, h)
    raise unknown_choice("projection", name, PROJECTIONS)


@dataclass(frozen=True)
class Layout:
    """A factor layout.

    Attributes
    ----------
    name : str
        Registry key or a custom name.
    factors : tuple of (str, int)
        ``(projection, texture index)`` per factor, in product order.
    texture_names : tuple of str
        One name per texture ("p", "q", ...).
    description : str
        One line for help texts (not part of the layout's identity or of files).
    """

    name: str
    factors: tuple
    texture_names: tuple
    description: str = field(default="", compare=False)

    def __post_init__(self):
        used = sorted({t for _, t in self.factors})
        if used != list(range(len(self.texture_names))):
            raise InputError(f"layout {self.name}: factors use textures {used}, "
                             f"expected 0..{len(self.texture_names) - 1}")
        for p, _ in self.factors:
            if p not in PROJECTIONS:
                raise unknown_choice("projection", p, PROJECTIONS)

    @property
    def n_textures(self) -> int:
        return len(self.texture_names)

    @property
    def reciprocal(self) -> bool:
        """True when swapping ωi and ωo leaves the product unchanged *by construction*:
        the textures read at ωi and at ωo are the same multiset, and no factor reads d
        (d(ωo, ωi) = (-dx, -dy, dz), which a free texture does not respect)."""
        tex_of = {}
        for p, t in self.factors:
            tex_of.setdefault(p, []).append(t)
        return "d" not in tex_of and sorted(tex_of.get("wi", [])) == sorted(tex_of.get("wo", []))

    def to_dict(self) -> dict:
        return {"name": self.name, "factors": [list(f) for f in self.factors],
                "texture_names": list(self.texture_names)}

    @classmethod
    def from_dict(cls, d: dict) -> "Layout":
        return cls(d["name"], tuple((str(p), int(t)) for p, t in d["factors"]), tuple(d["texture_names"]))
