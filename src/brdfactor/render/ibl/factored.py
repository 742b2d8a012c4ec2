r"""Importance sampling of a factored BRDF from its own half-vector textures.

After Lawrence, Rusinkiewicz & Ramamoorthi, "Efficient BRDF importance sampling using
a factored representation" (SIGGRAPH 2004): the factors of a
:class:`~brdfactor.factor.model.FactoredBRDF` that read the half vector
(``("h", t)`` in ``layout.factors``) carry its specular lobe, so :math:`h` is drawn from
a tabulated density proportional to the texture, and :math:`\omega_i` is the mirror
of :math:`\omega_o` about it:

.. math:: \omega_i = 2(\omega_o \cdot h)\,h - \omega_o, \qquad
          p(\omega_i) = \frac{p_h(h)}{4\,|\omega_o \cdot h|}

(the Jacobian of the reflection; Walter et al. 2007, eq. 14).

The densities of h are tabulated from the textures by :mod:`.halfvector`
(texel grids, and 1-D tables over :math:`\theta_h` for textures of height 1).

Several h factors in one product on the same grid and map are sampled as the
product of their textures; otherwise (different grids, several product terms) the
sampler is a mixture of one density per factor. A model with a diffuse part
(``kd``) and any model without an h factor mixes in cosine sampling
(:class:`~.sampling.CosineHemisphere`).
"""
from __future__ import annotations

import numpy as np

from .distributions import ONE_MINUS_EPS
from .halfvector import half_vector_densities
from .sampling import CosineHemisphere

#: mixture weight of cosine sampling for a model with a diffuse part ``kd``
KD_SHARE = 0.25


def reflect(wo: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Mirror ``wo (N, 3)`` about unit ``h (N, 3)``: :math:`2(\\omega_o\\cdot h)h - \\omega_o`."""
    return 2.0 * np.einsum("ij,ij->i", wo, h)[:, None] * h - wo


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


class FactoredSampler:
    r"""Local sampler of a factored BRDF: a mixture of its h densities and cosine sampling.

    .. math:: p(\omega_i \mid \omega_o) = \sum_k c_k\, \frac{p_{h,k}(h)}{4\,\omega_o\cdot h}
              + c_{\cos}\, \frac{\max(\omega_{i,z}, 0)}{\pi},
              \qquad h = \frac{\omega_i + \omega_o}{|\omega_i + \omega_o|},

    for :math:`\omega_{i,z} > 0` (0 below the horizon), with :math:`\sum_k c_k + c_{\cos} = 1`.
    ``u[:, 0]`` first picks the component, then is stretched back to [0, 1) for it. A drawn
    h below the horizon or with :math:`\omega_o \cdot h \le 0`, and a mirror direction below
    the horizon (where f = 0), are failed samples (pdf 0; see :mod:`.sampling`). Dropping
    the latter also drops the density's integrable singularity at
    :math:`\omega_i = -\omega_o` (h on the great circle orthogonal to :math:`\omega_o`).

    Parameters
    ----------
    fac : FactoredBRDF
        Any model with ``layout``, ``textures``, ``maps``, ``alpha`` (and optionally
        ``terms``, several such products, and ``kd``, a diffuse part).
    cosine : float or None
        The cosine share :math:`c_{\cos}`; default :data:`KD_SHARE` when the model has a
        non-zero ``kd``, else 0; 1 when it has no h factor (pure cosine sampling).
    weights : sequence of float or None
        Relative shares of the h densities (default equal).
    """

    frame = "local"
    name = "factored"

    def __init__(self, fac, cosine: float | None = None, weights=None):
        self.densities = half_vector_densities(fac)
        kd = getattr(fac, "kd", None)
        if not self.densities:
            cosine = 1.0
        elif cosine is None:
            cosine = KD_SHARE if kd is not None and np.any(np.asarray(kd) > 0) else 0.0
        w = np.ones(len(self.densities)) if weights is None else np.asarray(weights, dtype=np.float64)
        w = (1.0 - float(cosine)) * w / w.sum() if w.size else w
        self.shares = np.append(w, float(cosine))               # last: cosine
        self.cosine = CosineHemisphere()
        self._edges = np.concatenate([[0.0], np.cumsum(self.shares)])
        self._edges[-1] = 1.0

    def sample(self, u, wo):
        """Directions ``wi (N, 3)`` (local) and their density ``(N,)`` given ``wo (N, 3)``."""
        u = np.asarray(u, dtype=np.float64).reshape(-1, 2)
        wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)
        pick = np.clip(np.searchsorted(self._edges, u[:, 0], side="right") - 1, 0, self.shares.size - 1)
        lo, share = self._edges[pick], self.shares[pick]
        u = np.stack([np.clip((u[:, 0] - lo) / np.where(share > 0, share, 1.0), 0.0, ONE_MINUS_EPS),
                      u[:, 1]], axis=1)
        wi = np.zeros_like(wo)
        wi[:, 2] = 1.0
        ok = np.zeros(wo.shape[0], dtype=bool)
        for k, density in enumerate(self.densities + [None]):
            m = pick == k
            if not m.any():
                continue
            if density is None:
                wi[m], p = self.cosine.sample(u[m])
                ok[m] = p > 0
                continue
            h, p_h = density.sample(u[m])
            cos_oh = np.einsum("ij,ij->i", wo[m], h)
            r = _unit(reflect(wo[m], h))
            ok[m] = (p_h > 0) & (cos_oh > 0) & (r[:, 2] > 0)
            wi[m] = np.where(ok[m, None], r, wi[m])
        return wi, np.where(ok, self.pdf(wi, wo), 0.0)

    def pdf(self, wi, wo) -> np.ndarray:
        """The mixture density ``(N,)`` of ``wi (N, 3)`` given ``wo (N, 3)`` (local frame)."""
        wi = np.asarray(wi, dtype=np.float64).reshape(-1, 3)
        wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)
        p = self.shares[-1] * self.cosine.pdf(wi) if self.shares[-1] > 0 else np.zeros(wi.shape[0])
        if not self.densities:
            return p
        h = _unit(wi + wo)
        cos_oh = np.einsum("ij,ij->i", wo, h)
        good = (cos_oh > 0) & (wi[:, 2] > 0)
        jac = np.where(good, 4.0 * np.where(good, cos_oh, 1.0), np.inf)
        for share, density in zip(self.shares, self.densities):
            p = p + share * density.pdf(np.where(good[:, None], h, [0.0, 0.0, 1.0])) / jac
        return np.where(np.isfinite(p), p, 0.0)
