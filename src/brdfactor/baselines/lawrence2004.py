r"""Non-negative matrix factorization of a BRDF, in the manner of Lawrence et al. 2004.

J. Lawrence, S. Rusinkiewicz and R. Ramamoorthi, "Efficient BRDF Importance Sampling
Using a Factored Representation", ACM Transactions on Graphics 23(3) (SIGGRAPH 2004).

The sampled matrix (:mod:`.matrix`, any parameterisation of :mod:`.params`; the paper
uses the view direction and the half vector, ``param="viewhalf"``) is approximated per
channel by K non-negative terms,

.. math:: \min_{G, H \ge 0}\ \tfrac12 \sum_{ab} W_{ab}\,\big(F_{ab} - (GH)_{ab}\big)^2,

with per-entry weights W — 0 for missing or invalid entries, which is what the
paper's *weighted* NMF is for (measured data has holes and below-horizon pairs); by
default those entries get a low-weight continuation of their row instead
(``invalid_pairs="fill"``, :func:`.matrix.sample_matrix`), ``"mask"`` leaves them at 0.
Negative entries of F (an interpolant's undershoot) are given weight 0 too, counted
in ``meta["negative_masked"]``. Solvers:

``mu``    Lee & Seung's multiplicative updates ("Algorithms for non-negative matrix
          factorization", NIPS 2000), in their weighted form
          :math:`G \leftarrow G \circ \frac{(W\circ F)H^{\mathsf T}}{(W\circ GH)H^{\mathsf T}}`,
          :math:`H \leftarrow H \circ \frac{G^{\mathsf T}(W\circ F)}{G^{\mathsf T}(W\circ GH)}`;
          the objective never increases. (As in the paper; slow for K > 1.)
``hals``  Hierarchical alternating least squares (Cichocki & Phan 2009): each column
          of G, then row of H, set to its exact non-negative weighted least-squares
          minimiser with the others fixed; also monotone, and much faster.

Both run at most ``iters`` iterations and stop when the objective's relative decrease
over an iteration falls below ``tol``. Initial factors are seeded uniform random
numbers scaled to the data. Factors are non-negative by construction.
"""
from __future__ import annotations

import time

import numpy as np

from .._progress import progress_bar
from ..errors import InputError, unknown_choice
from .base import Baseline
from .matrix import build_matrix, build_model
from .options import MATRIX_OPTIONS, NMF_SOLVERS, SeparableOptions

EPS = 1e-300
#: the options :func:`fit_lawrence` takes as keywords (:class:`~.options.SeparableOptions`)
OPTIONS = ("terms",) + MATRIX_OPTIONS + ("solver", "iters", "tol", "seed")
#: default iteration limit and tolerance of the NMF
NMF_ITERS, NMF_TOL = 2000, 1e-10
REFERENCE = "Lawrence, Rusinkiewicz & Ramamoorthi, SIGGRAPH 2004"


def _objective(F, W, G, H):
    return 0.5 * np.sum(W * (F - G @ H) ** 2, axis=(1, 2))


def nmf(F: np.ndarray, K: int = 1, W: np.ndarray | None = None, *, solver: str = "mu",
        iters: int = NMF_ITERS, tol: float = NMF_TOL, seed=0, progress: bool = False):
    """Weighted NMF of a stack of matrices (one per channel), ``F ≈ G @ H``.

    Parameters
    ----------
    F : (C, M, N) array
        Data (entries < 0 must carry weight 0; they are set to weight 0 here).
    K : int
    W : (C, M, N) array of weights >= 0, optional
    solver : {"mu", "hals"}
    iters, tol : int, float
        Iteration limit; stop when ``(obj_prev - obj) <= tol * obj_prev`` in every channel.
    seed : int or Generator
    progress : bool
        A progress bar over iterations.

    Returns
    -------
    G : (C, M, K) >= 0, H : (C, K, N) >= 0, info : dict
        ``info["history"]`` is the objective :math:`\\tfrac12\\sum W(F-GH)^2` per
        iteration, ``(iterations + 1, C)``; ``iterations``; ``negative_masked``.
    """
    if solver not in NMF_SOLVERS:
        raise unknown_choice("NMF solver", solver, NMF_SOLVERS)
    F, W, K, neg = _prepare(F, W, K)
    G, H = _initial_factors(F, W, K, seed)
    step = _mu_step if solver == "mu" else _hals_step
    WF = W * F
    hist = [_objective(F, W, G, H)]
    it = 0
    with progress_bar(progress, total=iters, desc=f"NMF ({solver}, K={K})", unit="it") as bar:
        for it in range(1, iters + 1):
            step(F, W, WF, G, H)
            hist.append(_objective(F, W, G, H))
            bar.update(1)
            prev, obj = hist[-2], hist[-1]
            if np.all(prev - obj <= tol * np.maximum(prev, EPS)):
                break
    return G, H, {"history": np.array(hist), "iterations": it, "negative_masked": int(neg.sum())}


def _prepare(F, W, K):
    """``(F, W, K, neg)``: F as (C, M, N) float64 zeroed where W is 0, the weights with
    the negative entries of F (``neg``) set to 0, and K checked."""
    F = np.asarray(F, dtype=np.float64)
    if F.ndim == 2:
        F = F[None]
    C, M, N = F.shape
    K = int(K)
    if not 1 <= K <= min(M, N):
        raise InputError(f"terms must be in 1..{min(M, N)}, got {K}")
    W = np.ones_like(F) if W is None else np.broadcast_to(np.asarray(W, dtype=np.float64), F.shape).copy()
    if np.any(W < 0) or not np.all(np.isfinite(W)):
        raise InputError("NMF weights must be finite and >= 0")
    neg = (F < 0) & (W > 0)
    W[neg] = 0.0
    F = np.where(W > 0, F, 0.0)
    return F, W, K, neg


def _initial_factors(F, W, K, seed):
    """Seeded uniform random factors in [0.5, 1.5) scaled to the data's weighted mean."""
    C, M, N = F.shape
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    wsum = np.maximum(W.sum(axis=(1, 2)), EPS)
    scale = np.sqrt(np.maximum((W * F).sum(axis=(1, 2)) / wsum, EPS) / K)  # (C,)
    G = rng.uniform(0.5, 1.5, (C, M, K)) * scale[:, None, None]
    H = rng.uniform(0.5, 1.5, (C, K, N)) * scale[:, None, None]
    return G, H


def _mu_step(F, W, WF, G, H):
    """One weighted multiplicative update of G, then H, in place."""
    G *= (WF @ H.transpose(0, 2, 1)) / np.maximum((W * (G @ H)) @ H.transpose(0, 2, 1), EPS)
    H *= (G.transpose(0, 2, 1) @ WF) / np.maximum(G.transpose(0, 2, 1) @ (W * (G @ H)), EPS)


def _hals_step(F, W, WF, G, H):
    """One HALS sweep over the terms (each column of G, then row of H), in place."""
    E = F - G @ H
    for k in range(G.shape[2]):
        gk, hk = G[:, :, k:k + 1], H[:, k:k + 1, :]
        R = E + gk * hk
        WR = W * R
        gk = np.maximum((WR @ hk.transpose(0, 2, 1)) /
                        np.maximum(W @ (hk * hk).transpose(0, 2, 1), EPS), 0.0)
        hk = np.maximum((gk.transpose(0, 2, 1) @ WR) /
                        np.maximum((gk * gk).transpose(0, 2, 1) @ W, EPS), 0.0)
        G[:, :, k:k + 1], H[:, k:k + 1, :] = gk, hk
        E = R - gk * hk


def fit_lawrence(source, options: SeparableOptions | None = None, *, progress: bool = False, **kw):
    """Fit a K-term non-negative separable model to *source* (module docstring).

    Parameters
    ----------
    source : BRDFSource
    options : SeparableOptions, optional
        The options at once; keywords (*kw*) override its fields. They are those of
        :func:`.kautz1999.fit_kautz_mccool` (the same matrix: ``terms``, ``param``,
        ``map``, ``resolution``, ``cosine``, ``solid_angle``, ``relative``,
        ``invalid_pairs``) plus the NMF ``solver``, ``iters``, ``tol`` (default
        :data:`NMF_ITERS`, :data:`NMF_TOL`) and ``seed``.
    progress : bool
        A progress bar over the NMF iterations.

    Returns
    -------
    SeparableBRDF
        Non-negative; ``meta`` holds iterations, the final weighted relative residual
        per channel, the objective history's first/last values and the time.
    """
    opts = SeparableOptions.merge(options, kw, allowed=OPTIONS, what="fit_lawrence")
    t0 = time.perf_counter()
    mat = build_matrix(source, opts)
    t1 = time.perf_counter()
    G, H, info = nmf(mat.F, opts.terms, mat.W, solver=opts.solver,
                     iters=NMF_ITERS if opts.iters is None else opts.iters,
                     tol=NMF_TOL if opts.tol is None else opts.tol, seed=opts.seed, progress=progress)
    hist = info["history"]
    meta = {"baseline": "lawrence2004-nmf", "method": "nmf", "solver": opts.solver,
            "param": mat.param.name, "terms": opts.terms, "resolution": opts.resolution,
            "cosine": opts.cosine, "solid_angle": opts.solid_angle, "relative": opts.relative,
            "source": getattr(source, "name", str(source)), "reference": REFERENCE,
            "iterations": int(info["iterations"]), "negative_masked": info["negative_masked"],
            "objective_first": hist[0].tolist(), "objective_last": hist[-1].tolist(),
            "time_sample_s": t1 - t0, "time_s": time.perf_counter() - t0, "seed": str(opts.seed)}
    model = build_model(mat, G, H, meta,
                        name=f"{getattr(source, 'name', 'brdf')}-lawrence2004-nmf-k{opts.terms}")
    model.history = hist  # (iterations + 1, 3), not saved
    return model


#: registered by discovery (:data:`brdfactor.baselines.BASELINES`)
BASELINES = (
    Baseline("lawrence2004-nmf", "K-term weighted non-negative matrix factorization", REFERENCE, fit_lawrence,
             {"param": "wiwo", "solver": "mu"}, seeded=True),
)
