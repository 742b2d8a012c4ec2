r"""The ``qmr`` solver: the 2001 paper's path (McCool, Ang & Ahmad 2001, §3.3).

The paper solves the sparse least-squares problem with QMR on the normal
equations, starting from an *averaging* initial guess, coarse to fine:

1. at resolution R/4 the initial guess is, per texel, the (bilinear-weighted)
   average of :math:`\log f - \log\alpha_0` over the samples touching it, divided
   among the F factors (:math:`\log\alpha_0` the weighted mean of log f);
2. QMR (``scipy.sparse.linalg.qmr``) on :math:`(A^\top C A + R^\top R)x = A^\top C b`,
   applied matrix-free with the explicit sparse row matrix A (memory ∝ samples);
3. the log textures are upsampled bilinearly (the texture lookup itself, at the
   finer texel centres) to R/2 and then R as the next initial guesses.

The three channels are solved one after another with their own weights (masked
values have weight 0). Iterations stop at relative residual ``tol`` or ``maxiter``.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse.linalg as sla

from ..system import observed_unknowns, rows_matrix, taps
from ..texture import sample_texture
from .base import SolveResult, Solver

NAME = "qmr"


def averaging_guess(problem, A, data) -> np.ndarray:
    """The paper's averaging initial guess, ``(n_unknowns, 3)``."""
    F = len(problem.layout.factors)
    n = problem.n_unknowns
    X = np.zeros((n, 3))
    At = A.T.tocsr()
    for ch in range(3):
        c = data.c[:, ch]
        log_a = np.sum(c * data.b[:, ch]) / max(c.sum(), 1e-300)
        num = At @ (c * (data.b[:, ch] - log_a))
        den = At @ c
        x = np.divide(num, den, out=np.zeros(n), where=den > 0) / F
        x[-1] = log_a
        X[:, ch] = x
    return X


def upsample(coarse_problem, fine_problem, X: np.ndarray) -> np.ndarray:
    """Bilinear upsampling of the log textures of *X* to *fine_problem*'s sizes."""
    texs, log_a = coarse_problem.split(X)
    out = [None] * len(texs)
    for t, (h, w) in enumerate(fine_problem.sizes):
        s = (np.arange(w) + 0.5) / w
        tt = (np.arange(h) + 0.5) / h
        S, T = np.meshgrid(s, tt)
        st = np.stack([S.ravel(), T.ravel()], axis=1)
        out[t] = sample_texture(texs[t], st)
    return np.vstack(out + [np.atleast_2d(log_a)])


def levels(problem, min_size: int = 4):
    """The coarse-to-fine problems: R/4, R/2, R (coarse ones only if >= min_size)."""
    out = []
    for f in (0.25, 0.5):
        if min(min(s) for s in problem.sizes) * f >= min_size:
            out.append(problem.scaled(f))
    out.append(problem)
    return out


def _solve_level(problem, data, reg, X0, tol, maxiter, progress=None):
    idx, w = taps(problem, data.wi, data.wo)
    A = rows_matrix(idx, w, problem.n_unknowns)
    del idx, w
    At = A.T.tocsr()
    if X0 is None:
        X0 = averaging_guess(problem, A, data)
    n = problem.n_unknowns
    X = np.zeros((n, 3))
    its, res, conv = [], [], []
    for ch in range(3):
        c = data.c[:, ch]

        def mv(x, c=c):
            x = np.ravel(x)
            return At @ (c * (A @ x)) + reg.matvec(x)

        op = sla.LinearOperator((n, n), matvec=mv, rmatvec=mv, dtype=np.float64)
        rhs = At @ (c * data.b[:, ch])
        count = [0]

        def tick(xk, ch=ch):
            count[0] += 1
            if progress is not None and count[0] % 25 == 0:  # long solves show that they move
                progress.set_postfix_str(f"channel {'RGB'[ch]}, iteration {count[0]}")

        x, flag = sla.qmr(op, rhs, x0=X0[:, ch], rtol=tol, maxiter=maxiter, callback=tick)
        if progress is not None:
            progress.update(1)
        nb = max(np.linalg.norm(rhs), 1e-300)
        r = np.linalg.norm(mv(x) - rhs) / nb
        X[:, ch] = x
        its.append(count[0])
        res.append(float(r))
        conv.append(bool(flag == 0 or r <= tol))
    return X, its, res, conv


def solve(problem, data, make_reg, *, tol: float = 1e-10, x0=None, progress=None, maxiter: int = 5000,
          multires: bool = True):
    """Coarse-to-fine QMR (see the module doc). Returns ``X (n, 3), SolveResult``."""
    t0 = time.perf_counter()
    probs = levels(problem) if multires and x0 is None else [problem]
    X = x0
    info = {"levels": [], "multires": bool(multires)}
    prev = None
    for k, p in enumerate(probs):
        if prev is not None:
            X = upsample(prev, p, X)
        t1 = time.perf_counter()
        X, its, res, conv = _solve_level(p, data, make_reg(p), X, tol, maxiter, progress)
        info["levels"].append({"sizes": [list(s) for s in p.sizes], "iterations": its,
                               "residual": res, "time_s": time.perf_counter() - t1})
        prev = p
    observed = observed_unknowns(rows_matrix(*taps(problem, data.wi, data.wo), problem.n_unknowns), data.c)
    result = SolveResult(NAME, its, res, conv, time.perf_counter() - t0, info, observed)
    return X, result


SOLVERS = (Solver(NAME, "QMR on the normal equations, averaging guess, coarse to fine (the 2001 paper's)",
                  solve, lambda problem, data: 3 * len(levels(problem))),)
