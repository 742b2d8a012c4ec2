r"""One-sample estimators of the lighting integral at shading points.

At a surface point with shading frame :math:`(t, b, n)` and view direction
:math:`\omega_o`, the reflected radiance under an environment :math:`L_{env}` is

.. math:: L(\omega_o) = \int_{\Omega} f(\omega_i, \omega_o)\, L_{env}(\omega_i)\,
          \max(n\cdot\omega_i, 0)\, d\omega_i = \int g\, d\omega_i ,

and a direction :math:`\omega_i` drawn with density :math:`p` gives the unbiased
estimate :math:`g(\omega_i)/p(\omega_i)` (0 when :math:`p = 0`: a failed sample, whose
direction :math:`g` vanishes on by the samplers' contract). The MIS estimate adds one
sample of each technique, weighted by :func:`~.mis.mis_weight` (Veach 1997).

Local and world directions are related as in :mod:`brdfactor.render.reference`:
:math:`\omega^{loc} = (\omega\cdot t,\ \omega\cdot b,\ \omega\cdot n)` and back.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mis import mis_weight


def to_local(w: np.ndarray, t: np.ndarray, b: np.ndarray, n: np.ndarray) -> np.ndarray:
    """World directions ``w (N, 3)`` in the frames ``t, b, n (N, 3)``: ``(w·t, w·b, w·n)``."""
    return np.stack([np.einsum("ij,ij->i", w, t), np.einsum("ij,ij->i", w, b),
                     np.einsum("ij,ij->i", w, n)], axis=1)


def to_world(w: np.ndarray, t: np.ndarray, b: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Local directions ``w (N, 3)`` back to the world: :math:`w_x t + w_y b + w_z n`."""
    return w[:, 0:1] * t + w[:, 1:2] * b + w[:, 2:3] * n


@dataclass
class Techniques:
    """What an estimate needs: the BRDF, the environment and the sampling techniques.

    Attributes
    ----------
    source : BRDFSource
    envmap : EnvMap
    local : local sampler (BRDF sampling) or None
    world : EnvironmentSampler or None
    heuristic : {"power", "balance"} or None
        MIS of ``local`` and ``world`` when both are given.
    """

    source: object
    envmap: object
    local: object = None
    world: object = None
    heuristic: str | None = None

    @property
    def evaluations(self) -> int:
        """BRDF evaluations per sample (2 with MIS)."""
        return int(self.local is not None) + int(self.world is not None)


def integrand(tech: Techniques, wi: np.ndarray, world: np.ndarray, wo: np.ndarray,
              p: np.ndarray | None = None) -> np.ndarray:
    r""":math:`g = f(\omega_i, \omega_o)\, L_{env}(\omega)\, \omega_{i,z}` ``(N, 3)``
    (``wi``, ``wo`` local, ``world`` the same ``wi`` in the world; 0 below the horizon
    and, given the sample densities ``p (N,)``, where ``p = 0``)."""
    g = np.zeros((wi.shape[0], 3))
    up = wi[:, 2] > 0
    if p is not None:
        up &= p > 0
    if up.any():
        f = tech.source.eval(wi[up], wo[up], check=False)
        g[up] = f * tech.envmap.radiance(world[up]) * wi[up, 2:3]
    return g


def _weighted(tech, g, p_self, p_other):
    """``w g / p`` per sample, 0 where p = 0; ``w`` the MIS weight against the other
    technique's density ``p_other(mask)`` (a function, evaluated only where g ≠ 0), or 1."""
    out = np.zeros_like(g)
    live = (p_self > 0) & (g != 0).any(axis=1)
    if live.any():
        w = 1.0 if p_other is None else mis_weight(p_self[live], p_other(live), tech.heuristic)
        out[live] = g[live] * (w / p_self[live])[:, None]
    return out


def _safe(wi: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Failed samples (p = 0) point along +z so that lookups stay defined."""
    ok = (p > 0) & np.isfinite(wi).all(axis=1)
    return np.where(ok[:, None], wi, [0.0, 0.0, 1.0])


def estimate(tech: Techniques, u: np.ndarray, wo: np.ndarray, frame) -> np.ndarray:
    """One estimate ``(N, 3)`` per row, from ``u (N, 2 k)`` (two columns per technique,
    ``k`` = :attr:`Techniques.evaluations`), local view directions ``wo (N, 3)`` and the
    shading frames ``frame = (t, b, n)``, rows ``(N, 3)`` each."""
    out = np.zeros((wo.shape[0], 3))
    col = 0
    if tech.local is not None:
        wi, p = tech.local.sample(u[:, col:col + 2], wo)
        col += 2
        wi = _safe(wi, p)
        world = to_world(wi, *frame)
        g = integrand(tech, wi, world, wo, p)
        other = (lambda m: tech.world.pdf(world[m])) if tech.world is not None else None
        out += _weighted(tech, g, p, other)
    if tech.world is not None:
        world, p = tech.world.sample(u[:, col:col + 2])
        world = _safe(world, p)
        wi = to_local(world, *frame)
        g = integrand(tech, wi, world, wo, p)
        other = (lambda m: tech.local.pdf(wi[m], wo[m])) if tech.local is not None else None
        out += _weighted(tech, g, p, other)
    return out
