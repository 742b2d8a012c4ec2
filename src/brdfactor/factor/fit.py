r"""Fitting a factored BRDF: homomorphic factorization (McCool, Ang & Ahmad 2001).

.. math:: f(\omega_i, \omega_o) \approx \alpha \prod_j T_{t(j)}(\pi_j(\omega_i, \omega_o))
   \quad\Longrightarrow\quad \log f = \log\alpha + \sum_j \log T_{t(j)}(\pi_j)

is linear least squares in the log texel values (:mod:`brdfactor.factor.system`),
regularised by √λ-weighted Laplacian rows and gauge rows
(:mod:`brdfactor.factor.smoothness`), solved per colour channel with a shared
matrix (:mod:`brdfactor.factor.solvers`). Afterwards every texture is divided by
its maximum (per channel) and the scales are folded into α, so texels lie in (0, 1].

The samples, their weights and the treatment of invalid values: :mod:`brdfactor.factor.data`.
The options: :class:`~brdfactor.factor.config.FitConfig`; the diagnostics:
:class:`~brdfactor.factor.report.FitReport`.

Errors (``report.errors``, :mod:`brdfactor.factor.metrics`, float and 8-bit)
----------------------------------------------------------------------------
``fit``: on the fit samples (a seeded subset of at most :data:`METRIC_ROWS`).
``validation``: on ``validation`` fresh random pairs evaluated from the source for
analytic and dense sources; scattered measurements (fewer than
:data:`~brdfactor.base.source.SCATTERED_MAX`) are validated on held-out samples instead (K-fold, K = ``cv``
or 5: each value predicted by the model fitted without its fold); larger sample sets whose
``eval`` is only an interpolant (``source.interpolates``, or a bare :class:`SampleSet`) on
about ``validation`` held-out measurements of a model refitted without them
(:func:`brdfactor.factor.cv.holdout_errors`) — never on the interpolant.

Optional Gauss–Newton refinement (``refine=k``, :mod:`brdfactor.factor.refine`) then
fits the renderer's product of bilinear lookups instead of the log-linear
surrogate: exact recovery of planted products (the surrogate alone is biased by the
difference between interpolating logs and values), 10–20 % lower error on analytic
and measured BRDFs at 32², at about 4× the time of the plain fit — off by default.

The body of :func:`fit` is a sequence of named stages: :func:`~brdfactor.factor.data.prepare`
(gather samples), :func:`choose_lambda`, :func:`solve`, :func:`build_model`, :func:`score`.
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..base.source import BRDFSource, SampleSet, eval_chunked
from .._progress import progress_bar
from ..directions.sampling import sample_pairs
from ..errors import FitError, InputError
from .layouts import get_layout
from . import memory
from .config import DEFAULT_SAMPLES, INVALID, WEIGHTS, FitConfig
from .cv import LAM_GRID, cross_validate, holdout_errors, holdout_split, select_lambda
from .data import FLOOR_REL, ROTATE_ROWS, FitData, SampleSource, prepare
from .metrics import errors as error_metrics
from .metrics import evaluate as evaluate_metrics
from .model import FactoredBRDF
from .refine import gauss_newton
from .report import FitReport
from .smoothness import Regulariser
from .solvers import SolveResult, get_solver
from .sumfit import fit_sum, initial_terms, objective
from .system import Problem, observed_unknowns, rows_matrix, taps

#: metrics on the fit samples use at most this many (a seeded subset)
METRIC_ROWS = 50_000
#: largest system whose fit and held-out refit share one pass (three dense Grams at once)
SPLIT_MAX = 4096

__all__ = ["fit", "FitConfig", "FitReport", "build_model", "choose_lambda", "solve", "score", "SampleSource",
           "DEFAULT_SAMPLES", "FLOOR_REL", "ROTATE_ROWS", "METRIC_ROWS", "WEIGHTS", "INVALID"]


def build_model(problem, X, observed, meta=None, name=None, interpolation="linear") -> FactoredBRDF:
    r"""Solution ``X (n, 3)`` -> :class:`FactoredBRDF` with textures in (0, 1].

    Each texture (per channel) is divided by its maximum over the texels that data
    reach (``observed``; texels no sample touches are clipped to that maximum) and
    the scales go into α: :math:`\log\alpha = x_\alpha + \sum_j m_{t(j)}`.
    """
    texs, log_a = problem.split(X)
    obs, _ = problem.split(np.asarray(observed, dtype=bool))
    log_alpha = np.array(log_a, dtype=np.float64)
    maxima = []
    out = []
    for t, lt in enumerate(texs):
        o = obs[t]
        m = lt[o].max(axis=0) if o.any() else lt.reshape(-1, 3).max(axis=0)
        maxima.append(m)
        out.append(np.exp(np.minimum(lt - m, 0.0)))
    for _, t in problem.layout.factors:
        log_alpha = log_alpha + maxima[t]
    return FactoredBRDF(out, np.exp(log_alpha), problem.layout, problem.maps, meta=meta, name=name,
                        interpolation=interpolation)


def build_sum_model(problem, X, observed, kd, meta=None, name=None, interpolation="log") -> FactoredBRDF:
    """Solutions ``X`` (one ``(n_k, 3)`` per term of ``problem.terms()``) and *kd* ->
    :class:`FactoredBRDF` of the whole layout: each term normalised by :func:`build_model`
    (textures in (0, 1], its scale in its α)."""
    textures, alphas = [None] * problem.layout.n_textures, []
    for k, (prob, x, obs) in enumerate(zip(problem.terms(), X, observed)):
        part = build_model(prob, x, obs, interpolation=interpolation)
        for local, t in enumerate(problem.layout.term_textures(k)):
            textures[t] = part.textures[local]
        alphas.append(part.alphas[0])
    return FactoredBRDF(textures, np.array(alphas), problem.layout, problem.maps, meta=meta, name=name,
                        interpolation=interpolation, kd=kd)


class _Builder:
    """Solutions of one fit -> models: :func:`build_model` (or :func:`build_sum_model` for a
    list of term solutions) with the fit's name and interpolation."""

    def __init__(self, name: str, interpolation: str):
        self.name, self.interpolation = name, interpolation

    def __call__(self, problem, X, observed, meta=None, kd=None) -> FactoredBRDF:
        if isinstance(X, list):
            fac = build_sum_model(problem, X, observed, kd, meta=meta, name=self.name,
                                  interpolation=self.interpolation)
            fac._solution = [np.array(x, dtype=np.float64) for x in X]  # for term_unknowns (not saved)
            return fac
        return build_model(problem, X, observed, meta=meta, name=self.name, interpolation=self.interpolation)


def _regulariser(data: FitData):
    """``make_reg(problem, lam)``: the smoothness of a problem at λ, scaled by the data weight."""
    mean_weight = float(np.mean(data.samples.weight_total))
    return lambda problem, lam: Regulariser(problem, lam, mean_weight)


def choose_lambda(problem, data: FitData, config: FitConfig, build, progress: bool = True, refit=None):
    """λ of the fit: ``config.lam``, or with ``"auto"`` the minimiser of the K-fold held-out
    log RMSE over ``config.lam_grid`` (:func:`brdfactor.factor.cv.select_lambda`, K =
    ``config.cv`` or 5; with *refit*, e.g. :func:`sum_refit` for kd or a sum of products on
    scattered data, the CV of those refits). Returns
    ``(lam, cv_report or None)``."""
    if config.lam != "auto":
        return float(config.lam), None
    grid = config.lam_grid or LAM_GRID
    k = int(config.cv or 5)
    with progress_bar(progress, k * len(grid), "choosing λ by CV") as bar:
        return select_lambda(problem, data.samples, k, config.seed, build, grid, bar, refit=refit)


def sum_refit(problem, data: FitData, config: FitConfig, build):
    """A *refit* of :func:`brdfactor.factor.cv.cross_validate` for a fit with kd or a sum of
    products: :func:`solve_terms` (homomorphic start, then Levenberg–Marquardt) on the
    training rows only, one fit per λ — the nonlinear fit itself inside the K-fold CV."""
    def refit(train, lams):
        sub = replace(data, samples=data.samples.subset(train))
        if not np.all(sub.samples.weight_total > 0):
            raise FitError("a cross-validation fold has no valid training sample in some channel")
        for lam in lams:
            X, kd, _, observed = solve_terms(problem, sub, config, float(lam), progress=False)
            yield build(problem, X, observed, kd=kd)

    return refit


def solve(problem, data: FitData, config: FitConfig, lam: float, progress: bool = True, ne=None):
    """Solve the regularised system at λ with ``config.solver`` (then ``config.refine``
    Gauss–Newton steps); *ne*: a :class:`~brdfactor.factor.cv.HoldoutSplit` whose
    ``full`` normal equations are the data's, already accumulated, for a solver that
    takes them (it leaves its factor in ``ne.sink``). Returns ``X (n_unknowns, 3), SolveResult, refine_s or None``."""
    solver = get_solver(config.solver)
    make_reg = _regulariser(data)
    given = {"ne": ne.full, "factor_sink": ne.sink} if ne is not None and solver.takes_normal_equations else {}
    with progress_bar(progress, solver.progress_total(problem, data.samples), f"fitting ({solver.name})") as bar:
        X, result = solver.solve(problem, data.samples, lambda p: make_reg(p, lam), tol=config.tol,
                                 progress=bar, **given)
    if not np.all(np.isfinite(X)):
        raise FitError(f"the {solver.name} solver produced non-finite values")
    if result.observed is None:
        raise FitError(f"the {solver.name} solver did not report the observed unknowns (SolveResult.observed)")
    refine_s = None
    if config.refine:
        X, gn = gauss_newton(problem, data.samples, make_reg(problem, lam), X, steps=int(config.refine))
        result.info["gauss_newton"] = gn
        refine_s = gn["time_s"]
    return X, result, refine_s


def is_sum(config: FitConfig) -> bool:
    """True when the fit is nonlinear: an additive kd or a sum of products (:mod:`.sumfit`)."""
    return bool(config.kd) or get_layout(config.layout).n_terms > 1


#: kd of the starting point: this fraction of the channel's 2nd-percentile value
KD_START = 0.5


def term_unknowns(fac: FactoredBRDF, problem) -> list:
    """The unknowns ``X`` (one ``(n_k, 3)`` per term of ``problem.terms()``: log texels, then
    log α_k) that :func:`build_sum_model` turns into *fac* — a starting point for
    :func:`solve_terms` (texels that no data reached come back clipped)."""
    if fac.layout.name != problem.layout.name or [list(t.shape[:2]) for t in fac.textures] != \
            [list(s) for s in problem.sizes] or [m.spec() for m in fac.maps] != [m.spec() for m in problem.maps]:
        raise InputError(f"the starting model {fac.name!r} is not of this fit's layout, maps and resolutions")
    solution = getattr(fac, "_solution", None)
    if solution is not None:  # the unknowns themselves: unobserved texels unclipped (smooth)
        return [x.copy() for x in solution]
    X = []
    for k, alpha in enumerate(fac.alphas):
        logs = [np.log(np.maximum(fac.textures[t], 1e-300)).reshape(-1, 3) for t in problem.layout.term_textures(k)]
        X.append(np.vstack(logs + [np.log(np.maximum(np.asarray(alpha, dtype=np.float64), 1e-300))[None]]))
    return X


def solve_terms(problem, data: FitData, config: FitConfig, lam: float, progress: bool = True, start=None):
    r"""The fit of :math:`k_d + \sum_k P_k` (:mod:`brdfactor.factor.sumfit`): homomorphic solves
    of each term for the starting point (or the unknowns of *start*, a model of the same
    layout fitted before, e.g. on the held-out selection's pairs: :mod:`.auto`), then
    Levenberg–Marquardt. Never worse on the fit objective than the first term's product
    alone (kept if the joint fit does not beat it).
    Returns ``(X list, kd (3,), SolveResult, observed list)``."""
    t0 = time.perf_counter()
    terms = problem.terms()
    make_reg = _regulariser(data)
    regs = [make_reg(p, lam) for p in terms]

    def linear(prob, smp):
        return solve(prob, replace(data, samples=smp), config, lam, progress=False)[0]

    f = np.exp(data.samples.b)
    kd0 = np.array([KD_START * np.quantile(f[data.samples.c[:, ch] > 0, ch], 0.02) for ch in range(3)]) \
        if config.kd else np.zeros(3)
    if start is not None:
        X0 = term_unknowns(start, problem)
        kd0 = np.asarray(start.kd, dtype=np.float64) if config.kd else kd0
    else:
        X0 = initial_terms(terms, data.samples, linear, kd0 if config.kd else None)
    with progress_bar(progress, 3, f"fitting {'kd + ' if config.kd else ''}{problem.layout.n_terms} term(s) "
                                   "(Levenberg-Marquardt, per channel)") as bar:
        res = fit_sum(terms, data.samples, regs, X0, kd0, steps=config.steps, use_kd=config.kd, seed=config.seed,
                      progress=bar)
    X, kd = res.X, res.kd
    fallback = False
    if len(terms) == 1:  # kd + one product: the product alone (kd = 0) is a feasible point
        plain = linear(terms[0], data.samples)
        fallback = objective(terms, data.samples, [plain], np.zeros(3), regs, config.seed) < \
            objective(terms, data.samples, X, kd, regs, config.seed)
        if fallback:
            X, kd = [plain], np.zeros(3)
    observed = [observed_unknowns(rows_matrix(*taps(p, data.samples.wi, data.samples.wo), p.n_unknowns),
                                  data.samples.c) for p in terms]
    info = {"levenberg_marquardt": res.to_dict(), "kd_start": kd0.tolist(), "fell_back_to_product": bool(fallback),
            "start": "the homomorphic terms" if start is None else f"the model {start.name!r}"}
    result = SolveResult(f"{config.solver}+lm", [int(a) for a in res.steps], [float(o[-1]) for o in res.objective],
                         [True] * 3, time.perf_counter() - t0, info)
    return X, kd, result, observed


def _holdout_split(src, problem, data: FitData, config: FitConfig):
    """The :class:`~brdfactor.factor.cv.HoldoutSplit` of a product fit validated on held-out
    measurements (one pass accumulates the fit's and the refit's normal equations), or None."""
    if validates_on_holdout(src, data, config) and get_solver(config.solver).takes_normal_equations \
            and problem.n_unknowns <= SPLIT_MAX:
        return holdout_split(problem, data.samples, int(config.validation), config.seed)
    return None


def check_symmetry(src, problem, config: FitConfig) -> None:
    """Polar (1-D) maps model an isotropic BRDF: on an anisotropic source they are an error
    unless ``config.isotropic_approx`` asks for that approximation."""
    polar = [problem.layout.texture_names[t] for t, m in enumerate(problem.maps) if m.dims == 1]
    if polar and not src.isotropic and not config.isotropic_approx:
        what = "is not known to be isotropic" if isinstance(src, SampleSource) else "is anisotropic"
        raise InputError(f"{src.name} {what}, but the maps of {', '.join(polar)} are polar (1-D: θ "
                         "only), which cannot represent it; use 2-D maps (parabolic, concentric, orthographic) "
                         "or allow the isotropic approximation (isotropic_approx=True, --isotropic-approx)")


def check_validation(src, data: FitData, config: FitConfig) -> None:
    """A fit with kd or a sum of products is validated on fresh pairs of the source, or on
    scattered measurements by K-fold CV of its own refits (:func:`sum_refit`); the single
    held-out refit of a large interpolated measurement set is single-product only."""
    if not is_sum(config):
        return
    held_out = not data.scattered and data.origin != "random pairs" and \
        (isinstance(src, SampleSource) or src.interpolates)
    if held_out and (config.validation or config.cv):
        raise InputError(f"{src.name}: a fit with kd or a sum of products is validated on fresh pairs of the "
                         "source (or by K-fold CV on scattered measurements), but this source is validated on "
                         "held-out measurements (refits of a single product); use a single-product layout "
                         "without kd, or validation=0 (--validation 0)")


def _fit_sample_errors(fac, data: FitData, seed: int) -> dict:
    """Float and 8-bit errors on (a seeded subset of at most METRIC_ROWS of) the fit samples."""
    rows_all = data.samples
    rng = np.random.default_rng([int(seed), 3])
    n = len(rows_all)
    rows = np.arange(n) if n <= METRIC_ROWS else np.sort(rng.choice(n, METRIC_ROWS, False))
    fs = rows_all.subset(rows)
    f_ref = np.where(fs.c > 0, np.exp(fs.b), np.nan)
    f_float, f_8bit = fac.eval_float_and_8bit(fs.wi, fs.wo)
    return {"float": error_metrics(f_float, f_ref, fs.c > 0, fs.wi, fs.wo),
            "8bit": error_metrics(f_8bit, f_ref, fs.c > 0, fs.wi, fs.wo)}


def validates_on_holdout(src, data: FitData, config: FitConfig) -> bool:
    """True when the validation is on held-out measurements of a dense measured set
    (:func:`brdfactor.factor.cv.holdout_errors`), not on fresh pairs of the source."""
    return bool(config.validation) and not data.scattered and data.origin != "random pairs" and \
        (isinstance(src, SampleSource) or src.interpolates)


def score(fac, src, problem, data: FitData, config: FitConfig, lam: float, build, cv_report=None,
          progress: bool = True, split=None):
    """Errors of the fitted model (module docstring): on the fit samples, and on validation
    data — K-fold held-out samples for scattered measurements, fresh random pairs evaluated
    from *src* otherwise. Returns ``(errors, cv_report)`` (``cv_report["at_lam"]``: the
    K-fold errors at λ when ``config.cv`` is set for non-scattered data)."""
    err = {"fit": _fit_sample_errors(fac, data, config.seed)}
    cv, validation = config.cv, config.validation
    if data.scattered and (validation or cv):
        refit = sum_refit(problem, data, config, build) if is_sum(config) else None
        rep = cross_validate(problem, data.samples, [lam], int(cv or 5), config.seed, build, refit=refit)
        err["validation"] = {"float": rep["errors"][0], "kind": f"{rep['k']}-fold held-out samples"}
    elif validates_on_holdout(src, data, config):
        # eval away from the measurements is only an interpolant (or nothing): validate on
        # held-out measurements, with the model refitted without them
        err["validation"] = holdout_errors(problem, data.samples, lam, int(validation), config.seed, build,
                                           split)
    elif validation:
        vwi, vwo = sample_pairs(int(validation), "uniform", np.random.default_rng([int(config.seed), 4]))
        vf = eval_chunked(src, vwi, vwo, progress, "validation")
        err["validation"] = evaluate_metrics(fac, vwi, vwo, vf)
        err["validation"]["kind"] = f"{int(validation)} fresh random pairs"
    if cv and not data.scattered:
        rep = cross_validate(problem, data.samples, [lam], int(cv), config.seed, build)
        cv_report = dict(cv_report or {})
        cv_report["at_lam"] = rep["errors"][0]
    return err, cv_report


def expected_rows(src, samples, config: FitConfig) -> int:
    """Rows the fit will have (before any is gathered): the given or listed measurements
    (with their rotated copies), or the random pairs to draw — for :func:`memory.plan`."""
    if isinstance(samples, SampleSet):
        n, measured = len(samples), True
    elif config.samples is None and src.measured and src.sample_fit and src.samples() is not None:
        n, measured = len(src.samples()), True
    else:
        return int(config.samples or DEFAULT_SAMPLES)
    if measured and config.rotate and src.isotropic and n:
        n *= int(min(64, max(1, -(-ROTATE_ROWS // n))))
    return n


def _source(source, samples):
    """The :class:`BRDFSource` of a fit: a source as it is, a bare :class:`SampleSet` as a
    :class:`SampleSource`. Specs are resolved at the edges (:func:`brdfactor.fit`, the CLI)."""
    if isinstance(source, SampleSet):
        return SampleSource(source)
    if isinstance(source, BRDFSource):
        return source
    raise InputError(f"fit needs a BRDFSource or a SampleSet, got {type(source).__name__} {source!r}; "
                     "open a spec with brdfactor.open_source(spec), or call brdfactor.fit(spec, ...)")


def _config(config, overrides: dict, samples) -> FitConfig:
    """*config* (default FitConfig()) with the keyword *overrides*; an int *samples* is an option."""
    if samples is not None and not isinstance(samples, SampleSet):
        overrides = {**overrides, "samples": samples}
    if config is None:
        return FitConfig(**overrides)
    if not isinstance(config, FitConfig):
        raise InputError(f"config must be a FitConfig, got {type(config).__name__}")
    return config.replace(**overrides) if overrides else config


def fit(source, config: FitConfig | None = None, *, samples=None, progress: bool = True, start=None,
        **overrides) -> FactoredBRDF:
    r"""Factor a BRDF into positive texture maps (McCool, Ang & Ahmad 2001).

    Minimises, per colour channel, :math:`\sum_s c_s (\log\alpha + \sum_j \log
    T_{t(j)}(\pi_j(\omega_{i,s}, \omega_{o,s})) - \log f_s)^2` plus the √λ-weighted
    Laplacian smoothness of every log texture (module docstring).

    Parameters
    ----------
    source : BRDFSource or SampleSet
        What to fit (resolve specs with :func:`brdfactor.open_source`, or call
        :func:`brdfactor.fit`, which does).
    config : FitConfig, optional
        The options (default ``FitConfig()``: pqp, parabolic 32², λ = 0.1, ``fast``).
    samples : None, int or SampleSet
        A :class:`SampleSet` to fit instead of the source's own samples; an int is
        ``config.samples`` (random pairs).
    progress : bool
        tqdm bars on the long steps.
    start : FactoredBRDF, optional
        For a fit with kd or a sum of products: the Levenberg–Marquardt start, a model of
        the same layout, maps and resolutions (instead of the homomorphic terms).
    **overrides
        Any :class:`FitConfig` field (``layout="hd"``, ``lam="auto"``, ...), replacing
        the one of *config*: today's keyword calls keep working.

    Returns
    -------
    FactoredBRDF
        With ``report`` (:class:`FitReport`: λ, sample counts, solver diagnostics,
        times, errors on the fit samples and on validation data, float and 8-bit,
        invalid counts) and ``meta`` (the same, as stored in ``.bfac`` files).

    Raises
    ------
    FitError
        No sample, no valid value (in some channel), zero weights.
    InputError, SpecError
        Invalid options (named, with the valid choices).

    Examples
    --------
    >>> from brdfactor import open_source
    >>> from brdfactor.factor.fit import fit
    >>> fac = fit(open_source("ggx:alpha=0.3"), resolution=8, samples=2000, validation=500,
    ...           progress=False)
    >>> [t.shape for t in fac.textures], fac.report.layout
    ([(8, 8, 3), (8, 8, 3)], 'pqp')
    >>> bool(fac.report.errors["validation"]["float"]["log_rmse"] < 1)
    True
    """
    t_start = time.perf_counter()
    src = _source(source, samples)
    config = _config(config, overrides, samples)
    problem = Problem.make(config.layout, config.map, config.resolution)
    check_symmetry(src, problem, config)
    solver, memory_note = memory.plan(problem, expected_rows(src, samples, config), config)
    if solver != config.solver:
        config = config.replace(solver=solver)
    build = _Builder(f"{src.name} ({problem.layout.name})", config.model_interpolation)
    times = {}
    t0 = time.perf_counter()
    data = prepare(src, samples if isinstance(samples, SampleSet) else None, config, progress)
    times["samples_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    check_validation(src, data, config)
    sum_cv = is_sum(config) and data.scattered  # λ by CV of the nonlinear fit itself
    lam, cv_report = choose_lambda(problem if sum_cv else problem.terms()[0], data, config, build, progress,
                                   refit=sum_refit(problem, data, config, build) if sum_cv else None)
    times["lambda_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    kd, split = None, None
    if is_sum(config):
        X, kd, result, observed = solve_terms(problem, data, config, lam, progress, start)
        refine_s = None
    else:
        split = _holdout_split(src, problem, data, config)
        X, result, refine_s = solve(problem, data, config, lam, progress, ne=split)
        observed = result.observed
    times["solve_s"] = time.perf_counter() - t0 - (refine_s or 0.0)
    if refine_s is not None:
        times["refine_s"] = refine_s
    if memory_note:
        result.info["memory_fallback"] = memory_note
    fac = build(problem, X, observed, kd=kd)
    t0 = time.perf_counter()
    err, cv_report = score(fac, src, problem, data, config, lam, build, cv_report, progress, split)
    times["errors_s"] = time.perf_counter() - t0
    times["total_s"] = time.perf_counter() - t_start
    report = FitReport(
        source=src.name, origin=data.origin, layout=problem.layout.name, maps=[m.spec() for m in problem.maps],
        resolutions=[list(s) for s in problem.sizes], lam=lam, lam_requested=config.lam,
        solver=result.solver, weights=config.weights, weights_how=data.weights_how, invalid=config.invalid,
        seed=int(config.seed), refine=int(config.refine), interpolation=config.model_interpolation,
        samples=int(data.n_samples), rows=int(len(data.samples)), rotation_copies=data.copies,
        invalid_counts=data.counts, errors=err, times=times, solve=result.to_dict(), cv=cv_report,
        pairs=(config.pairs or "uniform") if data.origin == "random pairs" else None)
    fac.meta.update(report.to_meta())
    return fac
