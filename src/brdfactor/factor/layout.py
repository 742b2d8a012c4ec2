r"""Factor layouts: which texture each factor reads, at which projection of (ωi, ωo).

A layout is a list of factors :math:`(\pi_j, t(j))`; the model is

.. math:: f(\omega_i, \omega_o) \approx \alpha \prod_j T_{t(j)}\big(m_{t(j)}(\pi_j(\omega_i, \omega_o))\big)

with :math:`m_t` the hemisphere map of texture *t*. A layout may also be a **sum of
products** (``terms``: the term of each factor),

.. math:: f \approx k_d + \sum_{k=1}^{K} \alpha_k \prod_{j \in J_k} T_{t(j)}(\cdots),

each term with its own textures and α (a broad and a sharp lobe, say); :func:`sum_layout`
builds one from single-product layouts (``"pqpd+pqpd"`` in :func:`~brdfactor.factor.layouts.get_layout`).
The additive diffuse :math:`k_d` is a property of the model, not of the layout. Projections:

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
from .texture import bilinear_taps_into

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


def texel_offsets(sizes) -> np.ndarray:
    """First texel of each texture among the textures' texels concatenated in texture order,
    and their total at the end: ``(T + 1,)`` int64 for *sizes* ``[(H, W), ...]``."""
    return np.concatenate([[0], np.cumsum([h * w for h, w in sizes])]).astype(np.int64)


def lookup_taps(factors, maps, sizes, wi: np.ndarray, wo: np.ndarray):
    r"""The bilinear taps of every lookup of a layout, tap-major: the rows :math:`a_s` of
    the homomorphic system, and what a model's evaluation sums,

    .. math:: \log f_s = \log\alpha + \sum_j \sum_{k=1}^{4} w_{s,jk}\, u_{\mathrm{idx}_{s,jk}}.

    Parameters
    ----------
    factors : sequence of (projection, texture index)
        :attr:`Layout.factors`.
    maps : list of HemisphereMap, one per texture
    sizes : list of (H, W), one per texture
    wi, wo : (N, 3) arrays

    Returns
    -------
    idx : (4F, N) int64
        Texel of each tap, factor by factor (F factors), indexing the textures' texels
        concatenated in texture order (texture *t* starts at :math:`\sum_{u<t} H_u W_u`).
    w : (4F, N) float64
        Its weight (the four of a lookup sum to 1).
    """
    h = half_vector(wi, wo)
    n = wi.shape[0]
    off = texel_offsets(sizes)
    k = 4 * len(factors)
    idx = np.empty((k, n), dtype=np.int64)
    w = np.empty((k, n), dtype=np.float64)
    for j, (proj, t) in enumerate(factors):
        hh, ww = sizes[t]
        st = maps[t].forward(project(proj, wi, wo, h))
        bilinear_taps_into(st, ww, hh, idx[4 * j:4 * j + 4], w[4 * j:4 * j + 4], off[t])
    return idx, w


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
    terms : tuple of int
        The product term of each factor (a sum of products, module docstring); empty:
        one product. Terms are numbered 0..K-1 and share no texture.
    """

    name: str
    factors: tuple
    texture_names: tuple
    description: str = field(default="", compare=False)
    terms: tuple = ()

    def __post_init__(self):
        used = sorted({t for _, t in self.factors})
        if used != list(range(len(self.texture_names))):
            raise InputError(f"layout {self.name}: factors use textures {used}, "
                             f"expected 0..{len(self.texture_names) - 1}")
        for p, _ in self.factors:
            if p not in PROJECTIONS:
                raise unknown_choice("projection", p, PROJECTIONS)
        if self.terms:
            self._check_terms()

    def _check_terms(self):
        terms = tuple(int(k) for k in self.terms)
        if len(terms) != len(self.factors):
            raise InputError(f"layout {self.name}: {len(terms)} term indices for {len(self.factors)} factors")
        if sorted(set(terms)) != list(range(max(terms) + 1)):
            raise InputError(f"layout {self.name}: terms must be numbered 0..K-1, got {sorted(set(terms))}")
        owner = {}
        for (_, t), k in zip(self.factors, terms):
            if owner.setdefault(t, k) != k:
                raise InputError(f"layout {self.name}: texture {t} is read by terms {owner[t]} and {k}; "
                                 "the terms of a sum share no texture")
        object.__setattr__(self, "terms", terms if max(terms) > 0 else ())

    @property
    def n_terms(self) -> int:
        """K, the number of product terms (1 for a plain product)."""
        return max(self.terms) + 1 if self.terms else 1

    def term_of_factor(self) -> tuple:
        """The term of each factor, ``(len(factors),)`` ints (all 0 for one product)."""
        return self.terms or (0,) * len(self.factors)

    def term_textures(self, k: int) -> list:
        """The textures of term *k*, in increasing order."""
        return sorted({t for (_, t), kk in zip(self.factors, self.term_of_factor()) if kk == k})

    def term_layout(self, k: int) -> "Layout":
        """Term *k* alone, as a single-product layout with its textures renumbered 0.. in order."""
        texs = self.term_textures(k)
        local = {t: i for i, t in enumerate(texs)}
        factors = tuple((p, local[t]) for (p, t), kk in zip(self.factors, self.term_of_factor()) if kk == k)
        return Layout(f"{self.name}[{k}]" if self.terms else self.name, factors,
                      tuple(self.texture_names[t] for t in texs))

    @property
    def n_textures(self) -> int:
        return len(self.texture_names)

    @property
    def reciprocal(self) -> bool:
        """True when swapping ωi and ωo leaves the product unchanged *by construction*:
        the textures read at ωi and at ωo are the same multiset, and no factor reads d
        (d(ωo, ωi) = (-dx, -dy, dz), which a free texture does not respect)."""
        tex_of = {}
        for p, t in self.factors:  # terms share no texture: the multiset test holds per term
            tex_of.setdefault(p, []).append(t)
        return "d" not in tex_of and sorted(tex_of.get("wi", [])) == sorted(tex_of.get("wo", []))

    def to_dict(self) -> dict:
        d = {"name": self.name, "factors": [list(f) for f in self.factors],
             "texture_names": list(self.texture_names)}
        if self.terms:  # only sums carry it: single products are written as before
            d["terms"] = list(self.terms)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Layout":
        return cls(d["name"], tuple((str(p), int(t)) for p, t in d["factors"]), tuple(d["texture_names"]),
                   terms=tuple(int(k) for k in d.get("terms", ())))


def sum_layout(parts, name: str | None = None) -> Layout:
    """The sum of the single-product layouts *parts*: term k is ``parts[k]``, with its
    textures renumbered after those of the earlier terms and named with the term number
    from the second term on (``p``, ``q``, ``r``, ``p2``, ``q2``, ...).

    >>> lay = sum_layout([Layout("pp", (("wi", 0), ("wo", 0)), ("p",))] * 2)
    >>> lay.factors, lay.terms, lay.texture_names
    ((('wi', 0), ('wo', 0), ('wi', 1), ('wo', 1)), (0, 0, 1, 1), ('p', 'p2'))
    """
    parts = list(parts)
    if not parts:
        raise InputError("a sum layout needs at least one term")
    factors, names, terms = [], [], []
    for k, part in enumerate(parts):
        if part.n_terms > 1:
            raise InputError(f"layout {part.name} is already a sum; list its terms instead")
        base = len(names)
        factors += [(p, base + t) for p, t in part.factors]
        terms += [k] * len(part.factors)
        names += [n if k == 0 else f"{n}{k + 1}" for n in part.texture_names]
    return Layout(name or "+".join(p.name for p in parts), tuple(factors), tuple(names),
                  f"sum of {len(parts)} products", tuple(terms))
