r"""Tabulated densities of the half vector from a factored BRDF's textures.

*A square texture* ``(H, W)`` with map :math:`m` gives a 2-D piecewise-constant
density over its texels (:class:`~.distributions.Piecewise2D`) of weights
:math:`\bar T_{ij}\,\Omega_{ij}`, :math:`\bar T` the mean over RGB of :math:`\alpha_c T_c`
and :math:`\Omega_{ij} = \iint_{\text{texel}} |d\omega/ds\,dt|\,[\text{inside}]\,ds\,dt` the
texel's solid angle in the upper hemisphere (midpoint rule on a sub-grid, so a texel
cut by the horizon keeps its share); the point is uniform in (s, t) in the texel, so
:math:`p_h = p(s, t) / |d\omega/ds\,dt|` (:class:`TexelDensity`).

*A texture of height 1* ``(1, W)`` is a table over :math:`\theta_h` (a ``polar`` map:
``inverse((s, ·))`` gives the direction at ``s``). Bin ``k`` has weight
:math:`\bar T_k \cdot 2\pi(\cos\theta_k - \cos\theta_{k+1})` (its band's solid angle,
clipped to the upper hemisphere); ``s`` is uniform in the bin, :math:`\phi_h` uniform, so

.. math:: p_h(\omega_h) = \frac{p_s(s)\,|ds/d\theta|}{2\pi\sin\theta},

with :math:`d\theta/ds` from central differences of the map's inverse (:class:`PolarDensity`).

Several h factors in one product on the same grid and map are one density of the
product of their textures (:func:`half_vector_densities`).
"""
from __future__ import annotations

import numpy as np

from .distributions import Piecewise1D, Piecewise2D

#: sub-grid (per axis) of the midpoint rule for a texel's solid angle (fewer for textures
#: over 128 texels a side)
TEXEL_SUBDIVISION = 8
#: step in s of the central difference for dθ/ds of a 1-D (polar) table
DS_STEP = 1e-6


class TexelDensity:
    """The density of h over the texels of one ``(H, W)`` weight image and its map
    (module docstring); ``sample(u) -> (h, p_h)``, ``pdf(h)``, solid-angle measure."""

    def __init__(self, values: np.ndarray, hmap, subdivision: int = TEXEL_SUBDIVISION):
        self.map = hmap
        H, W = values.shape
        k = max(2, min(int(subdivision), 1024 // max(H, W)))  # bounded work for large textures
        s = (np.arange(W * k) + 0.5) / (W * k)
        t = (np.arange(H * k) + 0.5) / (H * k)
        st = np.stack(np.meshgrid(s, t), axis=-1).reshape(-1, 2)
        cell = hmap.jacobian(st) * hmap.inside(st) * (hmap.inverse(st)[:, 2] > 0)
        omega = cell.reshape(H, k, W, k).mean(axis=(1, 3)) / (H * W)
        self.solid_angle = omega
        self.distribution = Piecewise2D(values * omega)

    def sample(self, u):
        st, p_st = self.distribution.sample(u)
        h = self.map.inverse(st)
        return h, self._density(st, h, p_st)

    def pdf(self, h) -> np.ndarray:
        st = self.map.forward(h)
        return self._density(st, h, self.distribution.pdf(st))

    def _density(self, st, h, p_st):
        jac = self.map.jacobian(st)
        ok = self.map.inside(st) & (h[:, 2] > 0) & (jac > 0)
        return np.where(ok, p_st / np.where(ok, jac, 1.0), 0.0)


def polar_angle(w: np.ndarray) -> np.ndarray:
    """θ ``(N,)`` of directions ``w (N, 3)``, as ``atan2(|w_xy|, w_z)``: exact near the pole,
    where ``arccos(w_z)`` cannot tell θ = 10⁻⁸ from 0 (a central difference of it for
    dθ/ds was then 0, the density 0, and a sample drawn there weighed 10⁴ times the mean)."""
    return np.arctan2(np.hypot(w[:, 0], w[:, 1]), w[:, 2])


class PolarDensity:
    """The density of h from a 1-D table over θ_h (a height-1 texture; module docstring)."""

    def __init__(self, values: np.ndarray, hmap):
        self.map = hmap
        edges = np.linspace(0.0, 1.0, values.size + 1)
        cos_edges = np.clip(np.cos(self._theta(edges)), 0.0, 1.0)
        self.solid_angle = 2.0 * np.pi * np.abs(cos_edges[:-1] - cos_edges[1:])
        self.distribution = Piecewise1D(values * self.solid_angle)

    def _theta(self, s: np.ndarray) -> np.ndarray:
        st = np.stack([s, np.full_like(s, 0.5)], axis=1)
        return polar_angle(self.map.inverse(st))

    def _dtheta_ds(self, s: np.ndarray) -> np.ndarray:
        lo, hi = np.clip(s - DS_STEP, 0.0, 1.0), np.clip(s + DS_STEP, 0.0, 1.0)
        return np.abs(self._theta(hi) - self._theta(lo)) / np.maximum(hi - lo, 1e-300)

    def sample(self, u):
        u = np.asarray(u, dtype=np.float64).reshape(-1, 2)
        s, _, p_s = self.distribution.sample(u[:, 0])
        theta, phi = self._theta(s), 2.0 * np.pi * u[:, 1]
        h = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=1)
        return h, self._density(s, theta, p_s)

    def pdf(self, h) -> np.ndarray:
        h = np.asarray(h, dtype=np.float64).reshape(-1, 3)
        s = np.clip(self.map.forward(h)[:, 0], 0.0, 1.0)
        return np.where(h[:, 2] > 0, self._density(s, polar_angle(h), self.distribution.pdf(s)), 0.0)

    def _density(self, s, theta, p_s):
        jac = 2.0 * np.pi * np.sin(theta) * self._dtheta_ds(s)   # dω / (ds dφ/2π)
        ok = (jac > 0) & (theta < np.pi / 2)
        return np.where(ok, p_s / np.where(ok, jac, 1.0), 0.0)


def _terms(fac) -> list:
    """The product terms of a model (:meth:`FactoredBRDF.term_models`; a plain product: itself)."""
    return fac.term_models() if hasattr(fac, "term_models") else [fac]


def half_vector_densities(fac) -> list:
    """One h density (:class:`TexelDensity` or :class:`PolarDensity`) per group of h
    factors of every product term of *fac*: factors on one grid and map multiply."""
    out = []
    for term in _terms(fac):
        groups = {}
        for proj, t in term.layout.factors:
            if proj != "h":
                continue
            tex, hmap = term.textures[t], term.maps[t]
            key = (tex.shape, hmap)
            value = np.mean(np.asarray(term.alpha)[None, None, :] * tex, axis=2)
            groups[key] = groups[key] * value if key in groups else value
        for (shape, hmap), value in groups.items():
            out.append(PolarDensity(value[0], hmap) if shape[0] == 1 else TexelDensity(value, hmap))
    return out
