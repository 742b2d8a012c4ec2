r"""Interpolation of scattered BRDF measurements (shared by the CURET and scattered readers).

The measurements :math:`f_k` at direction pairs :math:`(\omega_{i,k}, \omega_{o,k})` are
the ground truth; :meth:`ScatteredInterpolant.__call__` only *interpolates* between them
so that a scattered source can be evaluated anywhere. The method is a local modified
Shepard interpolation (Shepard 1968, "A two-dimensional interpolation function for
irregularly-spaced data"):

* every pair is embedded as the point :math:`x = (\omega_i, \omega_o) \in \mathbb{R}^6`
  (two unit vectors of the local frame), with the Euclidean distance
  :math:`\|x - x_k\|^2 = \|\omega_i - \omega_{i,k}\|^2 + \|\omega_o - \omega_{o,k}\|^2`;
* for an isotropic source the pair is embedded instead by invariants of rotations about
  the normal, :math:`x = (z_i, z_o, \omega_{i,xy}\cdot\omega_{o,xy},
  (\omega_i \times \omega_o)_z) \in \mathbb{R}^4` (``z`` the cosines; the last two are
  :math:`\sin\theta_i \sin\theta_o \cos\Delta\phi` and :math:`\dots\sin\Delta\phi`),
  which is continuous everywhere (also at the pole) and makes the interpolant exactly
  isotropic;
* for a reciprocal source every measurement is also entered with its directions swapped,
  :math:`(\omega_{o,k}, \omega_{i,k})`, so the interpolant is exactly reciprocal
  (the distance is symmetric under swapping both pairs);
* the value at :math:`x` is the inverse-distance weighted mean of its ``k`` nearest
  (embedded) measurements,

  .. math:: \hat f(x) = \frac{\sum_j v_j\, d_j^{-p} f_j}{\sum_j v_j\, d_j^{-p}},

  per RGB channel, where :math:`v_j \in \{0, 1\}` is the validity of measurement ``j``
  in that channel (invalid measurements never contribute). A query that coincides with
  a measurement (:math:`d < 10^{-12}`) returns that measurement (the mean of all
  coincident valid ones). A channel whose ``k`` neighbours are all invalid returns 0.

The interpolant reproduces the measurements, is continuous except where the set of
``k`` nearest neighbours changes (the jumps are small when ``k`` is large compared with
the local sampling density), and never leaves the range of the measured values.
"""
from __future__ import annotations

import copy

import numpy as np

#: distance below which a query is taken to coincide with a measurement
EXACT = 1e-12


class ScatteredInterpolant:
    """k-nearest-neighbour inverse-distance interpolation of scattered BRDF samples.

    Parameters
    ----------
    wi, wo : (N, 3) float64
        Measured light and view directions (unit, upper hemisphere).
    f : (N, 3) float64
        Measured RGB values (entries where ``valid`` is False are ignored).
    valid : (N, 3) bool
        Usable measurements.
    reciprocal : bool
        Enter every measurement twice, once with ``wi`` and ``wo`` swapped.
    isotropic : bool
        Use the rotation-invariant embedding (the interpolant is then isotropic).
    k : int
        Number of neighbours (clipped to the number of embedded points).
    power : float
        Exponent ``p`` of the inverse-distance weights.
    """

    def __init__(self, wi, wo, f, valid, *, reciprocal: bool = True, isotropic: bool = False,
                 k: int = 8, power: float = 2.0):

        self.isotropic = bool(isotropic)
        x = self.embed(wi, wo)
        fv = np.where(valid, f, 0.0)
        vv = valid.astype(np.float64)
        if reciprocal:
            x = np.concatenate([x, self.embed(wo, wi)], axis=0)
            fv = np.concatenate([fv, fv], axis=0)
            vv = np.concatenate([vv, vv], axis=0)
        self.k = int(max(1, min(k, x.shape[0])))
        self.power = float(power)
        self.reciprocal = bool(reciprocal)
        from scipy.spatial import cKDTree  # lazily: 0.15 s to import, needed only to interpolate

        self._tree = cKDTree(x)
        self._fv = fv
        self._vv = vv

    def with_values(self, f) -> "ScatteredInterpolant":
        """The same interpolant (pairs, neighbours, weights, validity) of other values
        ``f (N, 3)`` at the measured pairs, in the order they were given.

        The interpolant is linear in the values, so ``a.with_values(g)(wi, wo) -
        a(wi, wo)`` is the interpolated difference ``g - f``: two sets of values at the
        measured pairs are compared anywhere with exactly the same weights.
        """
        f = np.asarray(f, dtype=np.float64)
        n = self._fv.shape[0] // (2 if self.reciprocal else 1)
        if f.shape != (n, self._fv.shape[1]):
            raise ValueError(f"with_values: expected values of shape {(n, self._fv.shape[1])}, got {f.shape}")
        other = copy.copy(self)
        fv = np.where(self._vv[:n] > 0, np.nan_to_num(f, nan=0.0), 0.0)
        other._fv = np.concatenate([fv, fv], axis=0) if self.reciprocal else fv
        return other

    def embed(self, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        """The embedding of ``(N, 3)`` pairs: ``(N, 6)``, or ``(N, 4)`` if isotropic."""
        if not self.isotropic:
            return np.concatenate([wi, wo], axis=1)
        dot_xy = wi[:, 0] * wo[:, 0] + wi[:, 1] * wo[:, 1]
        cross_z = wi[:, 0] * wo[:, 1] - wi[:, 1] * wo[:, 0]
        return np.stack([wi[:, 2], wo[:, 2], dot_xy, cross_z], axis=1)

    def __call__(self, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        """Interpolated values at ``(N, 3)`` direction pairs; returns ``(N, 3)``."""
        q = self.embed(wi, wo)
        d, j = self._tree.query(q, k=self.k)
        if self.k == 1:
            d, j = d[:, None], j[:, None]
        exact = d < EXACT
        with np.errstate(divide="ignore"):
            w = np.where(exact, 0.0, d ** -self.power)
        hit = exact.any(axis=1)
        if hit.any():  # coincident measurements take all the weight
            w[hit] = exact[hit].astype(np.float64)
        wv = w[:, :, None] * self._vv[j]              # (N, k, 3)
        num = np.einsum("nkc,nkc->nc", wv, self._fv[j])
        den = wv.sum(axis=1)
        out = np.zeros_like(num)
        np.divide(num, den, out=out, where=den > 0)
        return out

    def describe(self) -> dict:
        """Parameters of the interpolant, for ``info()``."""
        space = "rotation invariants (z_i, z_o, dot_xy, cross_z)" if self.isotropic else "(wi, wo)"
        return {"method": f"k-nearest inverse-distance (modified Shepard) in {space}",
                "k": self.k, "power": self.power, "reciprocal_symmetrised": self.reciprocal,
                "isotropic": self.isotropic}
