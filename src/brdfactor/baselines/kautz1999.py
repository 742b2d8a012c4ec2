r"""Separable approximations by SVD and by the normalized decomposition.

J. Kautz and M. D. McCool, "Interactive Rendering with Arbitrary BRDFs using
Separable Approximations", Eurographics Rendering Workshop 1999, pp. 247–260
(after A. Fournier, "Separating Reflection Functions for Linear Radiosity", 1995).

The BRDF is sampled as a matrix :math:`F_{ab} = f(u_a, v_b)` over texel-centre
directions (:mod:`.matrix`) and approximated per colour channel by

.. math:: F \approx \sum_{k=1}^{K} g_k h_k^{\mathsf T}.

``method="svd"``
    The truncated singular value decomposition (the K largest singular triplets, by
    ARPACK — scipy.sparse.linalg.svds — or numpy.linalg.svd): the rank-K matrix
    of least (weighted) squared error. With weights that are an outer product
    :math:`W = r c^{\mathsf T}` (uniform, solid angle in (ωi, ωo), cosine in (ωi, ωo)) this
    is exact: the SVD of :math:`\mathrm{diag}(\sqrt r) F \mathrm{diag}(\sqrt c)`, unscaled.
    With general per-entry weights (invalid pairs of the half/difference
    parameterisation and their low-weight continuation, masked measurements, cosine
    weights in (h, d)) no closed form exists (Srebro & Jaakkola,
    "Weighted low-rank approximations", ICML 2003): the SVD of the zero-filled matrix
    starts alternating weighted least squares (each row of G, then of H, is a K×K
    normal-equations solve), run to a relative decrease below ``tol``.
    Terms beyond the first are signed.
``method="normalized"``
    The normalized decomposition, one term, positive for positive f: our reading of
    the paper's definition (its text was not at hand) is

    .. math:: g_a = \Big(\tfrac{\sum_b W_{ab} F_{ab}^2}{\sum_b W_{ab}}\Big)^{1/2}, \qquad
              h_b = \frac{\sum_a W_{ab} F_{ab}/g_a}{\sum_a W_{ab}}

    (each row's RMS, then the mean of the rows normalised by it — one pass over the
    data, "online", and no storage beyond the result). It is exact for a separable f
    when W is an outer product, not otherwise (the row RMS then sees different
    columns per row).
"""
from __future__ import annotations

import time

import numpy as np
from scipy.sparse.linalg import svds

from ..errors import InputError, unknown_choice
from .base import Baseline
from .matrix import build_matrix, build_model
from .options import MATRIX_OPTIONS, SeparableOptions

METHODS = ("svd", "normalized")
#: the options :func:`fit_kautz_mccool` takes as keywords (:class:`~.options.SeparableOptions`)
OPTIONS = ("terms",) + MATRIX_OPTIONS + ("iters", "tol")
#: weighted alternating least squares: default iteration limit and tolerance
ALS_ITERS, ALS_TOL = 500, 1e-12
REFERENCE = "Kautz & McCool, Eurographics Rendering Workshop 1999"


def _outer_weights(W: np.ndarray):
    """``(r, c)`` with ``W == outer(r, c)`` (to rounding), or None."""
    r = W.sum(axis=1)
    tot = r.sum()
    if tot <= 0:
        return None
    c = W.sum(axis=0) / tot
    if np.abs(W - np.outer(r, c)).max() <= 1e-12 * W.max():
        return r, c
    return None


def _top_svd(X, K):
    """The K largest singular triplets, in decreasing order. ARPACK (matrix-vector
    products) for K well below the matrix size: unlike a full LAPACK SVD it stays fast
    on a machine whose cores are oversubscribed."""
    m = min(X.shape)
    if m > 32 and K < m // 2:
        v0 = np.random.default_rng(0).standard_normal(X.shape[1])
        U, S, Vt = svds(X, k=K, v0=v0 / np.linalg.norm(v0), tol=0)
        order = np.argsort(S)[::-1]
        return U[:, order], S[order], Vt[order]
    U, S, Vt = np.linalg.svd(X, full_matrices=False)
    return U[:, :K], S[:K], Vt[:K]


def _svd_scaled(F, r, c, K):
    sr, sc = np.sqrt(r), np.sqrt(c)
    U, S, Vt = _top_svd(sr[:, None] * F * sc[None, :], K)
    root = np.sqrt(S[:K])
    G = np.divide(U[:, :K] * root, sr[:, None], out=np.zeros((F.shape[0], K)), where=sr[:, None] > 0)
    H = np.divide(root[:, None] * Vt[:K], sc[None, :], out=np.zeros((K, F.shape[1])), where=sc[None, :] > 0)
    return G, H, S


def _wls_rows(F, W, H, ridge):
    """Rows of G minimising sum_b W_ab (F_ab - G_a . H_b)^2 for fixed H (K, N)."""
    K = H.shape[0]
    A = (W @ (H[:, None, :] * H[None, :, :]).reshape(K * K, -1).T).reshape(-1, K, K)
    A += ridge * np.eye(K)
    B = (W * F) @ H.T
    return np.linalg.solve(A, B[:, :, None])[:, :, 0]


def svd_terms(F: np.ndarray, K: int = 1, W: np.ndarray | None = None, *, iters: int = 500,
              tol: float = 1e-12):
    """Rank-K weighted least-squares factors of one channel (see the module docstring).

    Parameters
    ----------
    F : (M, N) array
    K : int, number of terms
    W : (M, N) array of weights >= 0, optional (default all 1)
    iters, tol : int, float
        Alternating-least-squares limits, used only when W is not an outer product.

    Returns
    -------
    G : (M, K), H : (K, N), info : dict
        ``singular_values`` (the K largest, of the weight-scaled or zero-filled
        matrix), ``solver`` ("svd" or "weighted-als"), ``iterations``, ``history``.
    """
    F = np.asarray(F, dtype=np.float64)
    M, N = F.shape
    if not 1 <= K <= min(M, N):
        raise InputError(f"terms must be in 1..{min(M, N)}, got {K}")
    W = np.ones_like(F) if W is None else np.asarray(W, dtype=np.float64)
    rc = _outer_weights(W)
    info = {"iterations": 0, "history": []}
    if rc is not None:
        G, H, S = _svd_scaled(F, rc[0], rc[1], K)
        info["solver"] = "svd"
    else:
        G, H, S = _svd_scaled(np.where(W > 0, F, 0.0), np.ones(M), np.ones(N), K)
        ridge = 1e-12 * max(float(np.sum(W * F * F)) / max(M, N), 1e-300)
        prev = np.sum(W * (F - G @ H) ** 2)
        info["solver"] = "weighted-als"
        info["history"].append(float(prev))
        for it in range(1, iters + 1):
            G = _wls_rows(F, W, H, ridge)
            H = _wls_rows(F.T, W.T, G.T, ridge).T
            obj = float(np.sum(W * (F - G @ H) ** 2))
            info["history"].append(obj)
            info["iterations"] = it
            if prev - obj <= tol * prev:
                break
            prev = obj
    for k in range(K):  # sign convention: each g_k sums to >= 0
        if G[:, k].sum() < 0:
            G[:, k] *= -1
            H[k] *= -1
    info["singular_values"] = S[:K].tolist()
    return G, H, info


def normalized_decomposition(F: np.ndarray, W: np.ndarray | None = None):
    """The one-term normalized decomposition of one channel (module docstring).

    Returns ``G (M, 1)``, ``H (1, N)``.
    """
    F = np.asarray(F, dtype=np.float64)
    W = np.ones_like(F) if W is None else np.asarray(W, dtype=np.float64)
    rw = W.sum(axis=1)
    g = np.sqrt(np.divide((W * F * F).sum(axis=1), rw, out=np.zeros(F.shape[0]), where=rw > 0))
    Wg = W * (g > 0)[:, None]
    q = np.divide(F, g[:, None], out=np.zeros_like(F), where=g[:, None] > 0)
    cw = Wg.sum(axis=0)
    h = np.divide((Wg * q).sum(axis=0), cw, out=np.zeros(F.shape[1]), where=cw > 0)
    return g[:, None], h[None, :]


def fit_kautz_mccool(source, options: SeparableOptions | None = None, *, method: str = "svd",
                     **kw):
    """Fit a separable model to *source* by SVD or the normalized decomposition.

    Parameters
    ----------
    source : BRDFSource
        Sampled with ``source.eval`` on all texel-centre pairs (for a scattered
        measured source, its interpolant).
    options : SeparableOptions, optional
        The options below at once; keywords override its fields.
    method : {"svd", "normalized"}
    **kw
        Options (:class:`~.options.SeparableOptions`):

        terms : int
            K, the number of terms (1 for ``normalized``).
        param : {"wiwo", "halfdiff", "halfdiff-rus", "viewhalf"}
            (u, v) parameterisation (:mod:`.params`); Kautz & McCool use wiwo and halfdiff.
        map : str or HemisphereMap
            Hemisphere map of all textures.
        resolution : int
            Side of every texture (see :func:`.separable.equal_storage_resolution`).
        cosine, solid_angle, relative : bool
            Weights of the fit (:mod:`.matrix`); ``relative`` fits relative rather than
            absolute error (not in the paper).
        invalid_pairs : {"fill", "mask"}
            Entries without a valid value (texel pairs of a reparameterisation that are no
            upper-hemisphere pair, invalid values): a low-weight continuation of their
            row, or weight 0 (:func:`.matrix.sample_matrix`).
        iters, tol
            Limits of weighted alternating least squares (SVD with per-entry weights;
            default :data:`ALS_ITERS`, :data:`ALS_TOL`).

    Returns
    -------
    SeparableBRDF
        ``meta`` holds the method, the per-channel relative residual on the matrix,
        singular values / iterations, invalid-entry counts and the time.
    """
    opts = SeparableOptions.merge(options, kw, allowed=OPTIONS, what="fit_kautz_mccool")
    _check_method(method, opts.terms)
    t0 = time.perf_counter()
    mat = build_matrix(source, opts)
    t1 = time.perf_counter()
    G, H, infos = _factor_channels(mat, method, opts)
    meta = _fit_meta(source, method, opts, mat, infos)
    meta.update({"time_sample_s": t1 - t0, "time_s": time.perf_counter() - t0})
    return build_model(mat, G, H, _with_solver_info(meta, method, infos),
                       name=f"{getattr(source, 'name', 'brdf')}-kautz1999-{method}-k{opts.terms}")


def _check_method(method: str, terms: int):
    if method not in METHODS:
        raise unknown_choice("Kautz-McCool method", method, METHODS)
    if method == "normalized" and terms != 1:
        raise InputError(f"the normalized decomposition has one term, got terms={terms}")


def _factor_channels(mat, method: str, opts: SeparableOptions):
    """``G (3, Mu, K)``, ``H (3, K, Mv)`` and the per-channel solver infos."""
    iters = ALS_ITERS if opts.iters is None else opts.iters
    tol = ALS_TOL if opts.tol is None else opts.tol
    Gs, Hs, infos = [], [], []
    for c in range(3):
        if method == "svd":
            G, H, info = svd_terms(mat.F[c], opts.terms, mat.W[c], iters=iters, tol=tol)
        else:
            (G, H), info = normalized_decomposition(mat.F[c], mat.W[c]), {}
        Gs.append(G)
        Hs.append(H)
        infos.append(info)
    return np.stack(Gs), np.stack(Hs), infos


def _fit_meta(source, method: str, opts: SeparableOptions, mat, infos) -> dict:
    return {"baseline": f"kautz1999-{method}", "method": method, "param": mat.param.name,
            "terms": opts.terms, "resolution": opts.resolution, "cosine": opts.cosine,
            "solid_angle": opts.solid_angle, "relative": opts.relative,
            "source": getattr(source, "name", str(source)), "reference": REFERENCE}


def _with_solver_info(meta: dict, method: str, infos) -> dict:
    if method == "svd":
        meta["solver"] = infos[0]["solver"]
        meta["iterations"] = [i["iterations"] for i in infos]
        meta["singular_values"] = [i["singular_values"] for i in infos]
    return meta


#: registered by discovery (:data:`brdfactor.baselines.BASELINES`)
BASELINES = (
    Baseline("kautz1999-svd", "K-term truncated SVD of the sampled BRDF matrix (signed for K > 1)",
             REFERENCE, fit_kautz_mccool, {"method": "svd", "param": "wiwo"}),
    Baseline("kautz1999-normalized", "normalized decomposition: one positive separable term",
             REFERENCE, fit_kautz_mccool, {"method": "normalized", "param": "wiwo"}, max_terms=1),
)
