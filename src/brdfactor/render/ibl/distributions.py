r"""Piecewise-constant distributions on [0, 1) and [0, 1)², sampled by inversion.

A 1-D distribution of ``n`` non-negative bin weights :math:`w_k` has the density

.. math:: p(x) = n\,\frac{w_k}{\sum_j w_j}, \qquad x \in [k/n, (k+1)/n),

and its inverse CDF maps a uniform :math:`u` to the bin :math:`k` with
:math:`C_k \le u < C_{k+1}` (:math:`C` the normalised cumulative sum) and to the point
:math:`x = (k + (u - C_k)/(C_{k+1} - C_k))/n` inside it.

The 2-D distribution of a weight image ``(H, W)`` is the product of a marginal over rows
and a conditional over the columns of each row (Pharr, Jakob & Humphreys, *Physically
Based Rendering*, 3rd ed., §13.6.7 "Piecewise-constant 2D distributions"):

.. math:: p(s, t) = p_{\text{row}}(t)\; p_{\text{col}}(s \mid t) = H W\,\frac{w_{ij}}{\sum w},
          \qquad t \in [i/H, (i+1)/H),\ s \in [j/W, (j+1)/W).

Here ``s`` runs along columns and ``t`` along rows (the texture convention of
:mod:`brdfactor.factor.texture`); ``u[:, 0]`` picks the column, ``u[:, 1]`` the row.
"""
from __future__ import annotations

import numpy as np

from ...errors import InputError

#: a uniform variate is kept strictly below 1 by this margin (so x < 1 as well)
ONE_MINUS_EPS = 1.0 - 2.0 ** -53


def _normalised_cdf(weights: np.ndarray) -> np.ndarray:
    """Rows of cumulative sums ``(..., n + 1)`` from 0 to 1 (uniform where a row sums to 0)."""
    w = np.asarray(weights, dtype=np.float64)
    c = np.concatenate([np.zeros(w.shape[:-1] + (1,)), np.cumsum(w, axis=-1)], axis=-1)
    total = c[..., -1:]
    flat = np.broadcast_to(np.linspace(0.0, 1.0, w.shape[-1] + 1), c.shape)
    c = np.where(total > 0, c / np.where(total > 0, total, 1.0), flat)
    c[..., -1] = 1.0
    return c


def _check_weights(weights, ndim: int) -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != ndim or min(w.shape) < 1:
        raise InputError(f"a piecewise-constant distribution needs a {ndim}-D array of weights, got {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise InputError("distribution weights must be finite and >= 0")
    if not w.sum() > 0:
        raise InputError("distribution weights are all zero")
    return w


class Piecewise1D:
    """A piecewise-constant density on [0, 1) with ``n`` bins of weights *weights* ``(n,)``.

    Attributes
    ----------
    cdf : (n + 1,) array
        Normalised cumulative weights, ``cdf[0] = 0``, ``cdf[n] = 1``.
    pmf : (n,) array
        Bin probabilities :math:`w_k / \\sum w`.
    """

    def __init__(self, weights):
        w = _check_weights(weights, 1)
        self.n = w.size
        self.cdf = _normalised_cdf(w)
        self.pmf = np.diff(self.cdf)

    def sample(self, u):
        """Invert the CDF: ``x (N,)`` in [0, 1), bin ``k (N,)`` and density ``p(x) (N,)``."""
        u = np.clip(np.asarray(u, dtype=np.float64), 0.0, ONE_MINUS_EPS)
        k = np.clip(np.searchsorted(self.cdf, u, side="right") - 1, 0, self.n - 1)
        width = self.pmf[k]
        frac = np.clip((u - self.cdf[k]) / np.where(width > 0, width, 1.0), 0.0, ONE_MINUS_EPS)
        return (k + frac) / self.n, k, self.n * width

    def pdf(self, x) -> np.ndarray:
        """Density ``p(x) (N,)`` at points *x* of [0, 1] (the last bin includes 1)."""
        k = np.clip(np.floor(np.asarray(x, dtype=np.float64) * self.n).astype(np.int64), 0, self.n - 1)
        return self.n * self.pmf[k]


class Piecewise2D:
    """A piecewise-constant density on [0, 1)² from a weight image ``(H, W)``
    (module docstring): marginal over the ``H`` rows, conditional over the ``W`` columns.

    The conditional CDFs of all rows are searched at once: row ``i``'s CDF is stored
    shifted by ``2 i`` in one increasing array, so one ``searchsorted`` finds every
    sample's column whatever its row.
    """

    def __init__(self, weights):
        w = _check_weights(weights, 2)
        self.height, self.width = w.shape
        self.rows = Piecewise1D(w.sum(axis=1))
        self.cond_cdf = _normalised_cdf(w)                      # (H, W + 1)
        self.cond_pmf = np.diff(self.cond_cdf, axis=1)           # (H, W)
        self._shifted = (self.cond_cdf + 2.0 * np.arange(self.height)[:, None]).ravel()
        # the column variate's bound in the shifted search, so that 2 i + u < 2 i + 1 exactly
        self._u_max = 1.0 - 4.0 * float(np.spacing(2.0 * self.height))

    def sample(self, u):
        """Map uniforms ``u (N, 2)`` to points ``st (N, 2)`` = (s, t) and their density ``(N,)``."""
        u = np.clip(np.asarray(u, dtype=np.float64).reshape(-1, 2), 0.0, ONE_MINUS_EPS)
        t, i, p_row = self.rows.sample(u[:, 1])
        pos = np.searchsorted(self._shifted, 2.0 * i + np.minimum(u[:, 0], self._u_max), side="right") - 1
        j = np.clip(pos - i * (self.width + 1), 0, self.width - 1)
        width = self.cond_pmf[i, j]
        frac = np.clip((u[:, 0] - self.cond_cdf[i, j]) / np.where(width > 0, width, 1.0), 0.0, ONE_MINUS_EPS)
        s = (j + frac) / self.width
        return np.stack([s, t], axis=1), p_row * self.width * width

    def pdf(self, st) -> np.ndarray:
        """Density ``(N,)`` at points ``st (N, 2)`` of [0, 1]²."""
        st = np.asarray(st, dtype=np.float64).reshape(-1, 2)
        i = np.clip(np.floor(st[:, 1] * self.height).astype(np.int64), 0, self.height - 1)
        j = np.clip(np.floor(st[:, 0] * self.width).astype(np.int64), 0, self.width - 1)
        return self.rows.n * self.rows.pmf[i] * self.width * self.cond_pmf[i, j]
