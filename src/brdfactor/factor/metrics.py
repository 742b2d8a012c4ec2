r"""Error metrics of a factorization against reference values.

With :math:`\hat f` the factored and :math:`f` the reference value, over the valid
entries (finite, > 0) of every channel:

``rel_rms``   :math:`\sqrt{\overline{((\hat f - f)/f)^2}}` — the 2001 paper's objective;
``rel_rms_trim``  ``rel_rms`` without the worst :data:`TRIM_FRACTION` (0.1 %) of the **pairs**
              (rows): with :math:`e_{ic} = (\hat f_{ic} - f_{ic})/f_{ic}` and :math:`V_i` the valid
              channels of pair :math:`i`, rank the :math:`P` pairs with a valid entry by their own
              relative RMS :math:`r_i = \sqrt{\sum_{c\in V_i} e_{ic}^2/|V_i|}`, drop the
              :math:`k = \lfloor` ``TRIM_FRACTION`` :math:`\cdot P\rfloor` largest (ties: any
              :math:`k` of them), and take :math:`\sqrt{\sum_{i\notin D}\sum_{c\in V_i} e_{ic}^2 /
              \sum_{i\notin D}|V_i|}` over the rest. Fewer than 1,000 pairs: :math:`k = 0`, equal to
              ``rel_rms``. Ranking by :math:`r_i` (not the largest channel) makes
              ``rel_rms_trim`` ≤ ``rel_rms`` always: the remaining pairs' mean square is a
              weighted mean of per-pair mean squares none above a dropped one's. A few pairs with
              a near-zero reference dominate ``rel_rms`` on some measured data (RGL); this shows
              the error of the rest;
``log_rmse``  :math:`\sqrt{\overline{(\log\hat f - \log f)^2}}` (what the fit minimises);
``cos_rmse``  :math:`\sqrt{\sum c(\hat f - f)^2 / \sum c}` with :math:`c = \cos\theta_i\cos\theta_o`
              (absolute, sr⁻¹: error as it shows when rendering);
``max_rel``   :math:`\max |\hat f - f|/f`.
"""
from __future__ import annotations

import numpy as np

from .smoothness import laplacian

#: fraction of the pairs (the worst, by their relative RMS) that ``rel_rms_trim`` leaves out
TRIM_FRACTION = 1e-3


def errors(f_hat: np.ndarray, f: np.ndarray, valid: np.ndarray | None = None, wi=None, wo=None) -> dict:
    """The metrics above, as a dict of floats (plus ``count``, the valid entries).

    Parameters
    ----------
    f_hat, f : (N, 3) arrays
    valid : (N, 3) bool, optional
        Entries to use (default: f finite and > 0).
    wi, wo : (N, 3) arrays, optional
        Directions, for ``cos_rmse`` (omitted without them).
    """
    f_hat = np.asarray(f_hat, dtype=np.float64)
    f = np.asarray(f, dtype=np.float64)
    f_hat, f = f_hat.reshape(len(f_hat), -1), f.reshape(len(f), -1)
    with np.errstate(invalid="ignore"):
        ok = (f > 0) & (f < np.inf) & np.isfinite(f_hat)
    if valid is not None:
        ok &= np.asarray(valid, dtype=bool).reshape(ok.shape)
    n = int(np.count_nonzero(ok))
    if n == 0:
        return {"count": 0, "rel_rms": float("nan"), "log_rmse": float("nan"),
                "cos_rmse": float("nan"), "max_rel": float("nan"), "rel_rms_trim": float("nan")}
    # on the whole arrays with the invalid entries set to 1 (error 0): no boolean gathers
    fs, hs = np.where(ok, f, 1.0), np.where(ok, f_hat, 1.0)
    d = hs - fs
    e = d / fs
    sq = e * e
    lg = np.log(np.maximum(hs, 1e-300))
    lg -= np.log(fs)
    out = {"count": n, "rel_rms": float(np.sqrt(sq.sum() / n)),
           "log_rmse": float(np.sqrt(np.einsum("ij,ij->", lg, lg) / n)), "max_rel": float(np.abs(e).max()),
           "rel_rms_trim": _trimmed(sq, ok, n, TRIM_FRACTION)}
    if wi is not None and wo is not None:
        c = np.clip(wi[:, 2], 0, 1) * np.clip(wo[:, 2], 0, 1)
        den = float(c @ _row_sum(ok))
        out["cos_rmse"] = float(np.sqrt(float(c @ _row_sum(d * d)) / max(den, 1e-300)))
    return out


def _row_sum(a: np.ndarray) -> np.ndarray:
    """Row sums of an (N, C) array as float64, column by column (reductions over a
    3-wide row axis are slow)."""
    out = a[:, 0].astype(np.float64)
    for j in range(1, a.shape[1]):
        out += a[:, j]
    return out


def _trimmed(sq: np.ndarray, ok: np.ndarray, n: int, fraction: float) -> float:
    """``rel_rms_trim`` from the squared relative errors *sq* (N, C) (0 off *ok*) of *n*
    valid entries."""
    cnt = _row_sum(ok)
    rows = cnt > 0
    k = int(np.floor(float(fraction) * np.count_nonzero(rows) + 1e-9))
    if k == 0:  # nothing to drop: exactly rel_rms
        return float(np.sqrt(sq.sum() / n))
    ssum, cnt = _row_sum(sq)[rows], cnt[rows]
    # the len - k smallest per-pair mean squares (a selection: no full sort)
    keep = np.argpartition(ssum / cnt, len(cnt) - k - 1)[:len(cnt) - k]  # 1 <= k < len(cnt)
    return float(np.sqrt(ssum[keep].sum() / cnt[keep].sum()))


def trimmed_rel_rms(f_hat: np.ndarray, f: np.ndarray, ok: np.ndarray, fraction: float = TRIM_FRACTION) -> float:
    """``rel_rms_trim`` of the module docstring: relative RMS over the valid entries *ok*
    ((N, C) bool, at least one) of the pairs left after dropping the ``floor(fraction · P)``
    pairs of largest own relative RMS (P: the pairs with a valid entry)."""
    f_hat = np.asarray(f_hat, dtype=np.float64)
    f = np.asarray(f, dtype=np.float64)
    ok = np.asarray(ok, dtype=bool)
    f_hat, f, ok = f_hat.reshape(len(f_hat), -1), f.reshape(len(f), -1), ok.reshape(len(ok), -1)
    fs = np.where(ok, f, 1.0)
    e = (np.where(ok, f_hat, 1.0) - fs) / fs
    return _trimmed(e * e, ok, int(np.count_nonzero(ok)), fraction)


def evaluate(fac, wi, wo, f, valid=None) -> dict:
    """Errors of FactoredBRDF *fac* at pairs (wi, wo) against *f*: ``{"float": ...,
    "8bit": ...}``, the latter with textures stored at 8 bits as the renderer samples
    them by default (:meth:`FactoredBRDF.eval` with ``quantize=fac.storage_8bit``, log8)."""
    both = getattr(fac, "eval_float_and_8bit", None)  # shared lookups where the model has them
    f_float, f_8bit = both(wi, wo) if both is not None else \
        (fac.eval(wi, wo, check=False), fac.eval(wi, wo, check=False, quantize=fac.storage_8bit))
    return {"float": errors(f_float, f, valid, wi, wo), "8bit": errors(f_8bit, f, valid, wi, wo)}


def laplacian_energy(fac) -> float:
    """:math:`\\sum_t \\|L \\log T_t\\|^2` over textures and channels (smoothness of a fit)."""

    e = 0.0
    for t in fac.textures:
        L = laplacian(t.shape[0], t.shape[1])
        lg = np.log(t.reshape(-1, 3))
        e += float(np.sum((L @ lg) ** 2))
    return e
