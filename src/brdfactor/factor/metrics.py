r"""Error metrics of a factorization against reference values.

With :math:`\hat f` the factored and :math:`f` the reference value, over the valid
entries (finite, > 0) of every channel:

``rel_rms``   :math:`\sqrt{\overline{((\hat f - f)/f)^2}}` — the 2001 paper's objective;
``log_rmse``  :math:`\sqrt{\overline{(\log\hat f - \log f)^2}}` (what the fit minimises);
``cos_rmse``  :math:`\sqrt{\sum c(\hat f - f)^2 / \sum c}` with :math:`c = \cos\theta_i\cos\theta_o`
              (absolute, sr⁻¹: error as it shows when rendering);
``max_rel``   :math:`\max |\hat f - f|/f`.
"""
from __future__ import annotations

import numpy as np

from .smoothness import laplacian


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
    ok = np.isfinite(f) & (f > 0)
    if valid is not None:
        ok &= valid
    ok &= np.isfinite(f_hat)
    n = int(ok.sum())
    if n == 0:
        return {"count": 0, "rel_rms": float("nan"), "log_rmse": float("nan"),
                "cos_rmse": float("nan"), "max_rel": float("nan")}
    rel = (f_hat[ok] - f[ok]) / f[ok]
    with np.errstate(divide="ignore", invalid="ignore"):
        lg = np.log(np.maximum(f_hat[ok], 1e-300)) - np.log(f[ok])
    out = {"count": n, "rel_rms": float(np.sqrt(np.mean(rel ** 2))),
           "log_rmse": float(np.sqrt(np.mean(lg ** 2))), "max_rel": float(np.max(np.abs(rel)))}
    if wi is not None and wo is not None:
        c = np.clip(wi[:, 2], 0, 1) * np.clip(wo[:, 2], 0, 1)
        c = np.broadcast_to(c[:, None], f.shape)[ok]
        out["cos_rmse"] = float(np.sqrt(np.sum(c * (f_hat[ok] - f[ok]) ** 2) / max(c.sum(), 1e-300)))
    return out


def evaluate(fac, wi, wo, f, valid=None) -> dict:
    """Errors of FactoredBRDF *fac* at pairs (wi, wo) against *f*: ``{"float": ...,
    "8bit": ...}``, the latter with textures stored at 8 bits as the renderer samples
    them by default (:meth:`FactoredBRDF.eval` with ``quantize=fac.storage_8bit``, log8)."""
    return {"float": errors(fac.eval(wi, wo, check=False), f, valid, wi, wo),
            "8bit": errors(fac.eval(wi, wo, check=False, quantize=fac.storage_8bit), f, valid, wi, wo)}


def laplacian_energy(fac) -> float:
    """:math:`\\sum_t \\|L \\log T_t\\|^2` over textures and channels (smoothness of a fit)."""

    e = 0.0
    for t in fac.textures:
        L = laplacian(t.shape[0], t.shape[1])
        lg = np.log(t.reshape(-1, 3))
        e += float(np.sum((L @ lg) ** 2))
    return e
