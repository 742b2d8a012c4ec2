r"""The ``fast`` solver (default): streamed normal equations, one Cholesky for three channels.

The data Gram :math:`G = \sum_s c_s a_s a_s^\top` and right-hand sides
:math:`r_{ch} = \sum_s c_{s,ch}\, a_s \log f_{s,ch}` are accumulated in one pass over
chunks of samples (:func:`brdfactor.factor.system.normal_equations`; memory is the
dense ``n × n`` Gram, independent of the number of samples: 34 MB for pqp at 32²,
0.54 GB at 64²). With the regulariser :math:`H = G + R^\top R` is symmetric positive
definite; it is Cholesky-factored once (LAPACK ``potrf``: float64 up to
:data:`DENSE64_MAX` unknowns, float32 above — half the time and memory) and the three
channels are solved together by preconditioned conjugate gradients on
:math:`H + \mathrm{corr}_{ch}` with that factor as preconditioner. When every channel
has the same valid samples and the factor is float64 this converges in one step;
a float32 factor needs a few (iterative refinement); per-channel mask corrections
(samples valid in some channels only) are low-rank and cost a few more. If PCG
stalls, the channel's own matrix is factored in float64 (recorded in ``info``).

Why dense: with data covering the hemisphere, a p texel read at ωi meets every p
texel read at ωo and a large share of the q texels, so the Gram's off-diagonal
blocks are dense (for the MERL grid at 32², about a quarter of all n² entries are
non-zero before any fill-in); a sparse Cholesky would fill in and lose to LAPACK.
"""
from __future__ import annotations

import contextlib
import time

import numpy as np
import scipy.linalg as sl

from ...errors import FitError
from ..system import CHUNK, normal_equations, observed_unknowns
from ..._threads import blas_threads
from .base import SolveResult, Solver

NAME = "fast"
#: largest system factored in float64 directly (above: float32 + refinement)
DENSE64_MAX = 4096


def _factor(H: np.ndarray, dtype):
    """Cholesky factor of symmetric *H* in *dtype* (one copy of H at that precision:
    the transposed view is Fortran-ordered, so LAPACK works in place on it). Systems
    up to :data:`DENSE64_MAX` unknowns are factored on one BLAS thread
    (:mod:`._threads`: robust on oversubscribed machines, ~0.1 s at 2049)."""
    A = H.astype(dtype, copy=True).T  # H is symmetric: A == H, F-contiguous
    ctx = blas_threads(1) if H.shape[0] <= DENSE64_MAX else contextlib.nullcontext()
    try:
        with ctx:
            return sl.cho_factor(A, lower=False, overwrite_a=True, check_finite=False)
    except np.linalg.LinAlgError:
        return None


def pcg_block(matvec, B: np.ndarray, psolve, X0: np.ndarray, tol: float, maxiter: int):
    """Preconditioned CG on the columns of ``B`` at once (one shared ``matvec``
    of an ``(n, k)`` block per iteration, independent scalars per column).

    Returns ``X, iterations (k,), relative residuals (k,)``.
    """
    X = X0.copy()
    nb = np.linalg.norm(B, axis=0)
    nb[nb == 0] = 1.0
    R = B - matvec(X)
    its = np.zeros(B.shape[1], dtype=int)
    active = np.linalg.norm(R, axis=0) > tol * nb
    if not active.any():
        return X, its, np.linalg.norm(R, axis=0) / nb
    Z = psolve(R)
    P = Z.copy()
    rz = np.einsum("ij,ij->j", R, Z)
    for _ in range(maxiter):
        AP = matvec(P)
        pap = np.einsum("ij,ij->j", P, AP)
        a = np.where(active, rz / np.where(pap == 0, 1, pap), 0.0)
        X += a * P
        R -= a * AP
        its += active
        active &= np.linalg.norm(R, axis=0) > tol * nb
        if not active.any():
            break
        Z = psolve(R)
        rz_new = np.einsum("ij,ij->j", R, Z)
        beta = np.where(active, rz_new / np.where(rz == 0, 1, rz), 0.0)
        P = Z + beta * P
        rz = rz_new
    res = np.linalg.norm(B - matvec(X), axis=0) / nb
    return X, its, res


def _system_matvec(H, corr):
    """``X -> (H + corr_ch) X`` column by column: the system of each channel (dense H shared,
    the sparse mask corrections per channel)."""
    def matvec(X):
        Y = H @ X
        for ch in range(X.shape[1]):
            if corr[ch] is not None:
                Y[:, ch] += corr[ch] @ X[:, ch]
        return Y

    return matvec


def solve_normal(ne, reg, *, tol: float = 1e-10, maxiter: int = 60, overwrite: bool = False,
                 factor_sink: list | None = None):
    """Solve the normal equations *ne* (:class:`NormalEquations`) with regulariser *reg*.

    Returns ``X (n, 3), SolveResult``. With ``overwrite`` the Gram in *ne* is reused
    as the system matrix (saves its memory; *ne* is then spent). *factor_sink*: a list
    that receives the preconditioner, ``psolve`` (the Cholesky solve of this system),
    for :func:`solve_nearby`.
    """
    t0 = time.perf_counter()
    H = ne.G if overwrite else ne.G.copy()
    reg.add_to_dense(H)
    n = H.shape[0]
    info = {"unknowns": n, "fallback": []}
    corr = ne.corr
    matvec = _system_matvec(H, corr)

    X = its = res = None
    tries = [np.float32, np.float64] if n > DENSE64_MAX else [np.float64]
    for dtype in tries:
        fac = _factor(H, dtype)
        if fac is None:
            info["fallback"].append(f"{np.dtype(dtype).name} factorization failed")
            continue
        info["factor_dtype"] = np.dtype(dtype).name

        def psolve(R, fac=fac, dtype=dtype):
            ctx = blas_threads(1) if n <= DENSE64_MAX else contextlib.nullcontext()
            with ctx:
                return sl.cho_solve(fac, R.astype(dtype), check_finite=False).astype(np.float64)

        X0 = psolve(ne.r)
        X, its, res = pcg_block(matvec, ne.r, psolve, X0, tol, maxiter if dtype == np.float64 else 25)
        its = its + 1  # the initial direct solve counts as one iteration
        if np.all(res <= tol * 10):
            if factor_sink is not None:
                factor_sink.append(psolve)
            break
        del fac, psolve
        info["fallback"].append(f"PCG with the {np.dtype(dtype).name} factor stalled")
    if X is None:
        raise FitError("the normal equations are not positive definite (no data and λ = 0?)")
    info["factor_s"] = time.perf_counter() - t0
    conv = res <= tol * 10
    for ch in np.flatnonzero(~conv):
        if corr[ch] is None:
            continue
        # a large mask correction: factor this channel's own matrix in float64
        Hc = H + corr[ch].toarray()
        f64 = _factor(Hc, np.float64)
        if f64 is None:
            continue
        x = sl.cho_solve(f64, ne.r[:, ch], check_finite=False)
        x += sl.cho_solve(f64, ne.r[:, ch] - Hc @ x, check_finite=False)
        nb = max(np.linalg.norm(ne.r[:, ch]), 1e-300)
        X[:, ch] = x
        res[ch] = np.linalg.norm(Hc @ x - ne.r[:, ch]) / nb
        its[ch] += 1
        conv[ch] = res[ch] <= tol * 10
        info["fallback"].append(f"channel {int(ch)} factored alone")
    info["mask_corrections"] = [c is not None for c in corr]
    result = SolveResult(NAME, its.tolist(), res.tolist(), conv.tolist(), time.perf_counter() - t0, info)
    return X, result


def solve_nearby(ne, reg, psolve, X0, *, tol: float = 1e-10, maxiter: int = 200):
    r"""Solve the normal equations *ne* with regulariser *reg* by PCG, preconditioned by
    *psolve*, the Cholesky solve of a nearby system (:func:`solve_normal`'s
    ``factor_sink``): a held-out refit on 10/11 of a fit's rows has
    :math:`H_{train} \approx H_{full}`, so a few O(n²) iterations replace a second
    O(n³) factorization. Spends *ne* (its Gram becomes the system matrix).
    Returns ``X (n, 3), SolveResult``."""
    t0 = time.perf_counter()
    H = ne.G
    reg.add_to_dense(H)
    corr = ne.corr
    matvec = _system_matvec(H, corr)

    X, its, res = pcg_block(matvec, ne.r, psolve, X0, tol, maxiter)
    conv = res <= tol * 10
    info = {"unknowns": H.shape[0], "preconditioner": "the Cholesky factor of a nearby system"}
    if not np.all(conv):  # far from the preconditioner's system after all: factor this one
        info["fallback"] = ["PCG with the nearby factor stalled"]
        ne.G = H
        reg_zero = _NoRegulariser()
        X, result = solve_normal(ne, reg_zero, tol=tol, overwrite=True)
        result.info.update(info)
        return X, result
    return X, SolveResult(NAME, its.tolist(), res.tolist(), conv.tolist(), time.perf_counter() - t0, info)


class _NoRegulariser:
    """A regulariser already added to the matrix."""

    @staticmethod
    def add_to_dense(H):
        return None


def solve(problem, data, make_reg, *, tol: float = 1e-10, x0=None, progress=None, chunk: int = CHUNK,
          ne=None, factor_sink: list | None = None):
    """Fit *data* on *problem*: accumulate, factor, solve (see the module doc).

    ``x0`` is unused (a direct method). *ne*: the :class:`NormalEquations` of *data*
    when already accumulated (they are spent: the Gram becomes the system matrix).
    Returns ``X (n, 3), SolveResult``.
    """
    t0 = time.perf_counter()
    if ne is None:
        ne = normal_equations(problem, data, chunk=chunk, progress=progress)
    elif progress is not None:
        progress.update(len(data))
    t_acc = time.perf_counter() - t0
    observed = observed_unknowns(ne)
    reg = make_reg(problem)
    X, result = solve_normal(ne, reg, tol=tol, overwrite=True, factor_sink=factor_sink)
    result.info["accumulate_s"] = t_acc
    result.observed = observed
    result.time_s = time.perf_counter() - t0
    return X, result


SOLVERS = (Solver(NAME, "streamed normal equations, one dense Cholesky for three channels (default)",
                  solve, lambda problem, data: len(data), takes_normal_equations=True),)
