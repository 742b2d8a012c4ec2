"""Test sources for the baselines: an analytic Blinn-Phong + Lambert BRDF and planted
separable models (themselves SeparableBRDFs, so a fit can reproduce them exactly)."""
from __future__ import annotations

import numpy as np

from brdfactor.base.source import BRDFSource
from brdfactor.baselines.matrix import fill_outside, texel_grid
from brdfactor.baselines.separable import SeparableBRDF
from brdfactor.directions import half_vector, sample_pairs


class GlossyTest(BRDFSource):
    r"""Lambert + a microfacet-like lobe: normalised Blinn-Phong distribution, Schlick's
    Fresnel and a softened visibility term,

    .. math:: f = \frac{k_d}{\pi} + k_s \frac{n + 2}{8\pi}
              \frac{(n\cdot h)^n\, F(\omega_i\cdot h)}{4 (\cos\theta_i + a)(\cos\theta_o + a)},
              \qquad F(c) = F_0 + (1 - F_0)(1 - c)^5

    (written here so these tests do not depend on models/). The lobe depends on h and,
    through F and the visibility, on the difference angle and the elevations: it is
    separable in no parameterisation, and smooth and bounded up to the horizon.
    ``f0=1, a=None`` leave a Blinn-Phong lobe, a function of h alone.
    """

    name = "glossy-test"

    def __init__(self, n=30.0, kd=(0.5, 0.3, 0.2), ks=(0.3, 0.35, 0.4), f0=0.05, a=0.3):
        self.n, self.kd, self.ks, self.f0 = float(n), np.array(kd), np.array(ks), float(f0)
        self.a = None if a is None else float(a)

    def _eval(self, wi, wo):
        h = half_vector(wi, wo)
        nh = np.clip(h[:, 2], 0.0, 1.0)
        c = np.clip(np.einsum("ij,ij->i", wi, h), 0.0, 1.0)
        fres = self.f0 + (1 - self.f0) * (1 - c) ** 5
        vis = 0.25 if self.a is None else 1.0 / (4 * (wi[:, 2] + self.a) * (wo[:, 2] + self.a))
        spec = (self.n + 2) / (2 * np.pi) * nh ** self.n * fres * vis
        return self.kd / np.pi + self.ks * spec[:, None]


def smooth_positive(dirs, seed):
    """(M, 3) smooth positive values of directions: 1 + ½ a_c·w + ¼ (b_c·w)², in [0.5, 1.75]."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(3, 3))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = rng.normal(size=(3, 3))
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    return 1.0 + 0.5 * dirs @ a.T + 0.25 * (dirs @ b.T) ** 2


def planted_texture(map_, res, seed, terms=1):
    grid = texel_grid(map_, res)
    tex = np.zeros((terms, res * res, 3))
    for k in range(terms):
        tex[k, grid.index] = smooth_positive(grid.dirs, seed + 17 * k)
    return fill_outside(tex.reshape(terms, res, res, 3), grid.inside)


def planted(param="wiwo", res=16, map_="parabolic", terms=1, seed=0):
    """A positive separable model whose texels come from smooth functions at texel centres."""
    return SeparableBRDF(planted_texture(map_, res, seed, terms), planted_texture(map_, res, seed + 1, terms),
                         param, map_, name=f"planted-{param}")


def rel_rms(a, b):
    return float(np.sqrt(np.mean(((a - b) / b) ** 2)))


def planted_observable(param="halfdiff", res=12, map_="parabolic", seed=0):
    """:func:`planted`, but with the texels that no valid texel pair observes (for a
    reparameterisation, e.g. h near the horizon with few valid d) filled from their
    neighbours as a fit must fill them, so that a fit can reproduce it exactly."""
    from brdfactor.baselines.matrix import sample_matrix

    src = planted(param, res, map_, seed=seed)
    mat = sample_matrix(src, param, map_, res, invalid_pairs="mask")
    known_u = (mat.W.sum(axis=2) > 0).all(axis=0)
    known_v = (mat.W.sum(axis=1) > 0).all(axis=0)
    texs = []
    for tex, grid, known in ((src.g, mat.grid_u, known_u), (src.h, mat.grid_v, known_v)):
        kn = np.zeros(res * res, dtype=bool)
        kn[grid.index[known]] = True
        texs.append(fill_outside(tex, kn.reshape(res, res)))
    return SeparableBRDF(texs[0], texs[1], param, map_, name=f"planted-{param}")


def log_errors_vs_constant(model, src, n: int = 4000, seed: int = 9):
    """``(log RMSE of model, log RMSE of the best constant in log space)`` on *n* fresh pairs of *src*."""
    wi, wo = sample_pairs(n, "uniform", np.random.default_rng(seed))
    f = src.eval(wi, wo)
    ok = np.isfinite(f) & (f > 0)
    logf = np.log(np.where(ok, f, 1.0))
    const = np.array([logf[ok[:, c], c].mean() for c in range(3)])
    e_const = np.sqrt(np.mean(((logf - const) ** 2)[ok]))
    e_fit = np.sqrt(np.mean(((np.log(np.maximum(model.eval(wi, wo), 1e-300)) - logf) ** 2)[ok]))
    return e_fit, e_const
