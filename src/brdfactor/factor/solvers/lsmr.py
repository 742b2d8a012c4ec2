r"""The ``lsmr`` solver: the stacked rectangular system, a check on the others.

Solves, per channel, the least-squares problem

.. math:: \min_x \left\| \begin{bmatrix} C^{1/2} A \\ R \end{bmatrix} x
          - \begin{bmatrix} C^{1/2} b \\ 0 \end{bmatrix} \right\|_2

(data rows and the smoothness/gauge/ridge rows of
:class:`~brdfactor.factor.smoothness.Regulariser`) with
``scipy.sparse.linalg.lsmr`` (Fong & Saunders 2011), never forming normal
equations: an independent code path to the same minimiser.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from ..system import observed_unknowns, rows_matrix, taps
from .base import SolveResult, Solver
from .qmr import averaging_guess

NAME = "lsmr"


def solve(problem, data, make_reg, *, tol: float = 1e-10, x0=None, progress=None, maxiter: int = 20000):
    """LSMR on the stacked system. Returns ``X (n, 3), SolveResult``."""
    t0 = time.perf_counter()
    idx, w = taps(problem, data.wi, data.wo)
    A = rows_matrix(idx, w, problem.n_unknowns)
    reg = make_reg(problem)
    Rr = reg.rows()
    if x0 is None:
        x0 = averaging_guess(problem, A, data)
    n = problem.n_unknowns
    X = np.zeros((n, 3))
    its, res, conv = [], [], []
    for ch in range(3):
        sc = np.sqrt(data.c[:, ch])
        M = sp.vstack([A.multiply(sc[:, None]).tocsr(), Rr], format="csr")
        rhs = np.concatenate([sc * data.b[:, ch], np.zeros(Rr.shape[0])])
        out = sla.lsmr(M, rhs, atol=tol * 1e-2, btol=tol * 1e-2, conlim=1e14, maxiter=maxiter,
                       x0=x0[:, ch])
        x, istop, itn = out[0], out[1], out[2]
        g = M.T @ rhs
        r = np.linalg.norm(M.T @ (M @ x) - g) / max(np.linalg.norm(g), 1e-300)
        X[:, ch] = x
        its.append(int(itn))
        res.append(float(r))
        conv.append(bool(istop in (1, 2, 4, 5) or r <= tol))
        if progress is not None:
            progress.update(1)
    return X, SolveResult(NAME, its, res, conv, time.perf_counter() - t0, {}, observed_unknowns(A, data.c))


SOLVERS = (Solver(NAME, "LSMR on the stacked rectangular system (a check of the others)", solve),)
