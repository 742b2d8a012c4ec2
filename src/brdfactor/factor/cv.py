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

from dataclasses import dataclass, field

import numpy as np

from ..errors import FitError
from .metrics import errors
from .smoothness import Regulariser
from .solvers.fast import solve_nearby, solve_normal
from .system import NormalEquations, normal_equations, observed_unknowns

#: default λ grid of lam="auto"
LAM_GRID = tuple(float(v) for v in np.logspace(-4, 3, 15))


#: seed stream of the folds of a fit's own cross-validation (λ selection, held-out errors)
FIT_FOLDS = 0xC5


def kfold_rows(groups, k: int, seed=0, stream: int = FIT_FOLDS, folds=None) -> list:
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
    list of k sorted (n_i,) int arrays, a partition of ``range(N)`` (only the folds
    listed in *folds*, when given).
    """
    ug, inv = group_index(groups)
    if k < 2:
        raise FitError(f"cross-validation needs K >= 2 folds, got {k}")
    if ug.size < k:
        raise FitError(f"cross-validation with K={k} folds needs at least {k} samples, got {ug.size}")
    # the shuffle of the distinct groups, as positions in ug (rng.permutation(ug) == ug[order])
    order = np.random.default_rng([int(seed), int(stream)]).permutation(ug.size)
    wanted = range(k) if folds is None else folds
    if inv.size == ug.size and inv[-1] == ug.size - 1 and np.array_equal(inv, np.arange(inv.size)):
        return [np.sort(order[i::k]) for i in wanted]  # one row per group: fold i holds order[i::k]
    fold_of_group = np.empty(ug.size, dtype=np.int64)
    fold_of_group[order] = np.arange(ug.size) % k
    f = fold_of_group[inv]
    return [np.flatnonzero(f == i) for i in wanted]


def group_index(groups):
    """``(distinct groups (sorted), index of each row's group)``; O(N) when the groups
    are already increasing (independent rows, no rotated copies)."""
    groups = np.asarray(groups)
    if groups.size and np.all(groups[1:] > groups[:-1]):
        return groups, np.arange(groups.size)
    return np.unique(groups, return_inverse=True)


def folds(data, k: int, seed=0) -> list:
    """Held-out rows of each of *k* folds of a fit's samples (split by sample group)."""
    return kfold_rows(data.group if data.group is not None else np.arange(len(data)), k, seed)


def _fit_without(problem, data, test, lams, build):
    """The models (one per λ in *lams*) fitted to the rows of *data* not in *test*: one
    accumulation of the normal equations, one Cholesky per λ."""
    train = np.setdiff1d(np.arange(len(data)), test, assume_unique=True)
    tr = data.subset(train)
    if not np.all(tr.weight_total > 0):
        raise FitError("a cross-validation fold has no valid training sample in some channel")
    ne = normal_equations(problem, tr)
    observed = observed_unknowns(ne)
    for lam in lams:
        X, _ = solve_normal(ne, Regulariser(problem, lam, float(np.mean(tr.weight_total))))
        yield build(problem, X, observed)


def holdout_rows(data, n_holdout: int, seed) -> tuple:
    """``(test rows, K)``: one fold of :func:`kfold_rows` (groups kept together) of about
    *n_holdout* groups, K = ⌈groups / n_holdout⌉."""
    groups = data.group if data.group is not None else np.arange(len(data))
    n_groups = int(group_index(groups)[0].size)
    k = max(2, -(-n_groups // max(1, int(n_holdout))))
    return kfold_rows(groups, k, seed, folds=[0])[0], k


@dataclass
class HoldoutSplit:
    """The normal equations of a fit's samples and of its held-out refit from one pass
    over the samples: ``full`` solves the fit, ``train = full - (held-out rows)`` the
    held-out refit (:func:`holdout_errors`), so validating costs a second Cholesky,
    not a second pass over the data."""

    test: np.ndarray
    k: int
    train: object
    full: object
    #: receives the full system's Cholesky solve (the fast solver's ``factor_sink``)
    sink: list = field(default_factory=list)


def holdout_split(problem, data, n_holdout: int, seed) -> HoldoutSplit:
    """Accumulate the :class:`HoldoutSplit` of *data* (see :func:`holdout_errors`)."""
    test, k = holdout_rows(data, n_holdout, seed)
    fold = np.zeros(len(data), dtype=bool)
    fold[test] = True
    # one pass: each chunk's taps computed once, the chunk scattered whole into the fit's
    # equations and its fold's columns into the fold's; the refit's are the difference
    ne_full, ne_test = normal_equations(problem, data, fold=fold)
    return HoldoutSplit(test, k, ne_full - ne_test, ne_full)


def holdout_errors(problem, data, lam: float, n_holdout: int, seed, build, split: HoldoutSplit | None = None) -> dict:
    """Errors on about *n_holdout* held-out measurements of a model refitted without them.

    The validation of large measured sample sets whose ``eval`` is only an interpolant
    (``source.interpolates``): one fold of :func:`kfold_rows` (groups kept together),
    K = ⌈groups / n_holdout⌉, predicted by the model fitted to the other rows — a
    measurement is never compared with an interpolant of its neighbours. *split*: the
    fold's normal equations when :func:`holdout_split` already accumulated them.
    Returns ``{"float": metrics, "8bit": metrics, "kind": str}``.
    """
    groups = data.group if data.group is not None else np.arange(len(data))
    if split is None:
        test, k = holdout_rows(data, n_holdout, seed)
        fac = next(_fit_without(problem, data, test, [lam], build))
    else:
        test, k = split.test, split.k
        if not np.all(split.train.weight > 0):
            raise FitError("the held-out validation fold leaves no valid training sample in some channel")
        observed = observed_unknowns(split.train)  # before the regulariser is added in place
        reg = Regulariser(problem, lam, float(np.mean(split.train.weight)))
        if split.sink:  # PCG preconditioned by the full fit's factor: no second factorization
            X, _ = solve_nearby(split.train, reg, split.sink[0], split.sink[0](split.train.r))
        else:
            X, _ = solve_normal(split.train, reg, overwrite=True)
        fac = build(problem, X, observed)
    te = data.subset(test)
    f_ref, valid = np.where(te.c > 0, np.exp(te.b), np.nan), te.c > 0
    f_float, f_8bit = fac.eval_float_and_8bit(te.wi, te.wo)
    return {"float": errors(f_float, f_ref, valid, te.wi, te.wo),
            "8bit": errors(f_8bit, f_ref, valid, te.wi, te.wo),
            "kind": f"{group_index(groups[test])[0].size} held-out measurements (1 of {k} folds, model refitted "
                    "without them)"}


def cross_validate(problem, data, lams, k: int, seed, build, progress=None, refit=None) -> dict:
    """Pooled held-out errors for each λ in *lams*.

    Parameters
    ----------
    build : callable(problem, X (n, 3), observed (n,)) -> FactoredBRDF
        Turns a solution into the model (the fit's own texture normalisation).
    refit : callable(train rows (sorted int array), lams) -> iterable of FactoredBRDF, optional
        The models (one per λ) fitted to the rows *train* of *data* only, for fits that are
        not the single homomorphic product of *problem*: kd or sums of products
        (:func:`brdfactor.factor.fit.sum_refit`), or the measurements plus pairs of a prior
        (:func:`prior_refit`). Default: the linear homomorphic solve (one accumulation of
        the normal equations per fold, one Cholesky per λ).

    Returns
    -------
    dict with ``lams``, ``log_rmse`` and ``rel_rms`` (one per λ), ``errors`` (the full
    metrics per λ, float) and ``k``.
    """
    lams = [float(v) for v in lams]
    preds = [[] for _ in lams]
    refs, valids, wis, wos = [], [], [], []
    for test in folds(data, k, seed):
        te = data.subset(test)
        if refit is None:
            models = _fit_without(problem, data, test, lams, build)
        else:
            models = refit(np.setdiff1d(np.arange(len(data)), test, assume_unique=True), lams)
        for li, fac in enumerate(models):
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


def scale_equations(ne: NormalEquations, s: float) -> NormalEquations:
    """The normal equations of the same rows with every weight multiplied by *s*."""
    s = float(s)
    return NormalEquations(ne.G * s, [None if c is None else (c * s).tocsr() for c in ne.corr], ne.r * s,
                           ne.weight * s, ne.n_samples)


def prior_refit(problem, data, prior, weight: float, build, cache: dict | None = None):
    r"""A *refit* of :func:`cross_validate`: the homomorphic product fitted to the training rows
    of *data* plus the rows of a prior made from those rows alone.

    ``prior(train) -> Samples`` gives rows (unit weight where valid) of something that
    continues the training data between them — for scattered measurements pairs of their
    interpolant, built without the held-out rows (so a held-out value never reaches its own
    refit). The prior's rows are scaled so their total weight is *weight* × the training
    rows' (``weight = 0``: the measurements alone, the plain refit); the smoothness is
    scaled by the total weight of both (:mod:`brdfactor.factor.smoothness`), as a fit to
    the union of the rows does. *cache* (a dict shared by the refits of one selection)
    keeps each fold's accumulated prior rows, so a grid of weights costs one accumulation
    per fold.
    """
    weight = float(weight)
    cache = {} if cache is None else cache

    def refit(train, lams):
        tr = data.subset(train)
        if not np.all(tr.weight_total > 0):
            raise FitError("a cross-validation fold has no valid training sample in some channel")
        ne = normal_equations(problem, tr)
        if weight > 0:
            key = np.asarray(train).tobytes()
            if key not in cache:
                cache[key] = normal_equations(problem, prior(train))
            ne_p = cache[key]
            # ne + scale_equations(ne_p, s), in one copy
            ne = ne.plus(ne_p, weight * float(np.mean(ne.weight)) / float(np.mean(ne_p.weight)))
        observed = observed_unknowns(ne)
        for lam in lams:
            X, _ = solve_normal(ne, Regulariser(problem, lam, float(np.mean(ne.weight))))
            yield build(problem, X, observed)

    return refit


def select_prior(problem, data, prior, lams, weights, k: int, seed, build, progress=None):
    """``(λ, weight, report)`` minimising the pooled held-out log RMSE (K-fold, the folds of
    :func:`folds`) of :func:`prior_refit` over the grid *lams* × *weights*. ``report``:
    ``lams``, ``weights``, ``log_rmse`` and ``rel_rms`` (one row per weight, one entry per
    λ), ``best`` ((weight index, λ index)) and ``k``."""
    cache: dict = {}
    rows = [cross_validate(problem, data, lams, k, seed, build, progress,
                           refit=prior_refit(problem, data, prior, w, build, cache)) for w in weights]
    scores = np.array([r["log_rmse"] for r in rows], dtype=np.float64)
    wi, li = np.unravel_index(int(np.nanargmin(scores)), scores.shape)
    rep = {"k": int(k), "lams": [float(v) for v in lams], "weights": [float(w) for w in weights],
           "log_rmse": scores.tolist(), "rel_rms": [r["rel_rms"] for r in rows], "best": [int(wi), int(li)],
           "errors": rows[wi]["errors"][li]}
    return float(lams[li]), float(weights[wi]), rep


def select_lambda(problem, data, k: int, seed, build, grid=None, progress=None, refit=None):
    """λ minimising the pooled held-out log RMSE over *grid* (of :func:`cross_validate`'s
    *refit* when given); returns ``(lam, report)``."""
    grid = LAM_GRID if grid is None else grid
    rep = cross_validate(problem, data, grid, k, seed, build, progress, refit=refit)
    scores = np.asarray(rep["log_rmse"])
    best = int(np.nanargmin(scores))
    rep["best"] = best
    return rep["lams"][best], rep
