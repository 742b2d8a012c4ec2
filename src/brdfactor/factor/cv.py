r"""Cross-validation of a factorization and the choice of λ.

K-fold: the samples (grouped: rows that are rotated copies of one measurement stay
together) are shuffled with the seed and split into K folds; each fold is predicted
by the model fitted on the other K−1 (the actual :class:`FactoredBRDF`, product of
bilinear lookups, as rendered). Errors are pooled over all held-out values.

``lam="auto"`` evaluates a log grid of λ (:data:`LAM_GRID`, dimensionless, see
:mod:`brdfactor.factor.smoothness`) and picks the one with the smallest pooled
held-out log RMSE. Each fold's normal equations are accumulated once and re-solved
for every λ (the Gram does not depend on λ), so the search costs K accumulations
and K·|grid| Cholesky factorizations. Essential for sparse data (CURET: 205 values).
"""
from __future__ import annotations

import numpy as np

from ..errors import FitError
from .metrics import errors
from .smoothness import Regulariser
from .solvers.fast import solve_normal
from .system import normal_equations, observed_unknowns

#: default λ grid of lam="auto"
LAM_GRID = tuple(float(v) for v in np.logspace(-4, 3, 15))


#: seed stream of the folds of a fit's own cross-validation (λ selection, held-out errors)
FIT_FOLDS = 0xC5


def kfold_rows(groups, k: int, seed=0, stream: int = FIT_FOLDS) -> list:
    """Held-out row indices of each of *k* folds: the distinct *groups* (rows that are
    copies of one measurement share a group and stay together) are shuffled with
    ``(seed, stream)`` and dealt to the folds in turn, so fold sizes differ by at most one
    group. The one K-fold splitter of brdfactor (the fit's cross-validation and the
    evaluation's held-out protocol, each with its own stream).

    Parameters
    ----------
    groups : (N,) int array
        Group of each row (``np.arange(N)`` for independent rows).
    k : int >= 2
    seed, stream : int

    Returns
    -------
    list of k sorted (n_i,) int arrays, a partition of ``range(N)``.
    """
    groups = np.asarray(groups)
    ug = np.unique(groups)
    if k < 2:
        raise FitError(f"cross-validation needs K >= 2 folds, got {k}")
    if ug.size < k:
        raise FitError(f"cross-validation with K={k} folds needs at least {k} samples, got {ug.size}")
    perm = np.random.default_rng([int(seed), int(stream)]).permutation(ug)
    fold_of_group = np.empty(ug.size, dtype=np.int64)
    fold_of_group[np.searchsorted(ug, perm)] = np.arange(ug.size) % k
    f = fold_of_group[np.searchsorted(ug, groups)]
    return [np.flatnonzero(f == i) for i in range(k)]


def folds(data, k: int, seed=0) -> list:
    """Held-out rows of each of *k* folds of a fit's samples (split by sample group)."""
    return kfold_rows(data.group if data.group is not None else np.arange(len(data)), k, seed)


def cross_validate(problem, data, lams, k: int, seed, build, progress=None) -> dict:
    """Pooled held-out errors for each λ in *lams*.

    Parameters
    ----------
    build : callable(problem, X (n, 3), observed (n,)) -> FactoredBRDF
        Turns a solution into the model (the fit's own texture normalisation).

    Returns
    -------
    dict with ``lams``, ``log_rmse`` and ``rel_rms`` (one per λ), ``errors`` (the full
    metrics per λ) and ``k``.
    """
    lams = [float(v) for v in lams]
    preds = [[] for _ in lams]
    refs, valids, wis, wos = [], [], [], []
    for test in folds(data, k, seed):
        train = np.setdiff1d(np.arange(len(data)), test, assume_unique=True)
        tr = data.subset(train)
        if not np.all(tr.weight_total > 0):
            raise FitError("a cross-validation fold has no valid training sample in some channel")
        ne = normal_equations(problem, tr)
        observed = observed_unknowns(ne)
        te = data.subset(test)
        for li, lam in enumerate(lams):
            reg = Regulariser(problem, lam, float(np.mean(tr.weight_total)))
            X, _ = solve_normal(ne, reg)
            fac = build(problem, X, observed)
            preds[li].append(fac.eval(te.wi, te.wo, check=False))
            if progress is not None:
                progress.update(1)
        refs.append(np.where(te.c > 0, np.exp(te.b), np.nan))
        valids.append(te.c > 0)
        wis.append(te.wi)
        wos.append(te.wo)
    f = np.vstack(refs)
    valid = np.vstack(valids)
    wi, wo = np.vstack(wis), np.vstack(wos)
    errs = [errors(np.vstack(p), f, valid, wi, wo) for p in preds]
    return {"k": int(k), "lams": lams, "log_rmse": [e["log_rmse"] for e in errs],
            "rel_rms": [e["rel_rms"] for e in errs], "errors": errs}


def select_lambda(problem, data, k: int, seed, build, grid=None, progress=None):
    """λ minimising the pooled held-out log RMSE over *grid*; returns ``(lam, report)``."""
    grid = LAM_GRID if grid is None else grid
    rep = cross_validate(problem, data, grid, k, seed, build, progress)
    scores = np.asarray(rep["log_rmse"])
    best = int(np.nanargmin(scores))
    rep["best"] = best
    return rep["lams"][best], rep
