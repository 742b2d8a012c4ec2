r"""``fit --auto``: the model of least held-out error within a storage budget.

Candidates (:func:`candidates`) span the representations of :mod:`brdfactor.factor`: the
2001 paper's products of 2-D maps (``pqp``, ``hd``), polar (1-D) factors for isotropic
sources (:mod:`~brdfactor.factor.maps.polar`), an additive diffuse term and sums of
products (:mod:`~brdfactor.factor.sumfit`) — each sized to the largest resolution whose
exact 8-bit storage (:func:`storage_bytes`: texels, α per term, kd, log8 constants) fits
``budget`` (default :data:`DEFAULT_BUDGET`, the 2×32×32 maps of the paper).

Selection never looks at the validation data a fit reports: every candidate is fitted to
:data:`SELECT_TRAIN` of a seeded set of :data:`SELECT_PAIRS` pairs (the source's own
measurements for a measured source; otherwise pairs drawn as the final fit's, by default
:data:`AUTO_PAIRS`: a share about the specular direction) and scored on the rest (log RMSE of the 8-bit model,
the fit's own objective); the winner is then refitted on the fit's full samples and
validated as any fit is. Scattered measurements (CURET) keep the single layout of
:data:`SCATTERED`, pqpd at the largest resolution within the budget (a nested CV per
candidate would multiply the cost by the number of candidates), fitted to the measurements
plus down-weighted pairs of their interpolant, λ and that weight by K-fold CV on the
measurements (:func:`fit_scattered`).
"""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .._progress import progress_bar
from ..base.source import SampleSet, eval_chunked, is_scattered
from ..formats._scattered_interp import ScatteredInterpolant
from ..directions.sampling import sample_pairs
from ..errors import InputError
from .config import FitConfig
from .cv import cross_validate, prior_refit, select_prior
from .data import draw_pairs, prepare
from .fit import _Builder, _fit_sample_errors, expected_rows, fit, is_sum
from .layouts import get_layout
from .maps import get_map
from .metrics import errors as error_metrics
from .model import LOG8_PARAM_BYTES
from .system import Problem, Samples

#: bytes of the default budget: two 32×32 RGB maps at 8 bits, α and their log8 constants
DEFAULT_BUDGET = 2 * 32 * 32 * 3 + 12 + 2 * LOG8_PARAM_BYTES
#: pairs of the held-out selection and the fraction the candidates are fitted to
SELECT_PAIRS, SELECT_TRAIN = 40_000, 0.8
#: Levenberg–Marquardt steps of the candidates (ranking them needs fewer than the final fit)
SELECT_STEPS = 8
#: the winner's refit starts from its selection fit (kd or sums), with at most this many LM steps
WARM_START, REFIT_STEPS = True, 8
#: random pairs of an unmeasured source (selection and final fit) unless the config names them:
#: uniform pairs leave a sharp highlight's peak texels to smoothness, which can extrapolate them
#: 16-470x above the source's peak (RGL malachite, chm_orange: 0.8-1.3x with mixed pairs)
AUTO_PAIRS = "mixed"
#: candidates fitted at once (each solve is mostly compiled code that releases the GIL)
THREADS = 2
#: the most texels of a polar (1-D) texture (more does not lower the held-out error)
POLAR_MAX = 128
#: most unknowns of a candidate fitted by Levenberg–Marquardt (kd or a sum): its dense steps cost
#: O(n³); larger 2-D candidates are capped at this size instead of filling the budget
LM_MAX_UNKNOWNS = 3000
#: λ of 2-D and of polar candidates (held-out studies: flat between 1e-4 and 1e-2 for polar maps)
LAM_2D, LAM_POLAR = 0.01, 0.01
#: the setting for scattered measured sources (:func:`fit_scattered`): the pqpd product
#: p(ωi)·q(h)·p(ωo)·r(d) of parabolic maps, at the largest resolution within the budget (26² at
#: the default), fitted to the measurements plus down-weighted pairs of their interpolant
#: (:data:`SCATTERED_PRIOR`), λ and the pairs' weight by ``cv``-fold CV on the measurements.
#: pqpd against the hd product of 32² maps (the setting until session 7), 5-fold held-out rel
#: RMS on CURET 1, 6, …, 56 at the same λ grid (2, 4): median 0.062 against 0.098, better on 11
#: of 12 (51: 0.061 against 0.057); pqp and pqr at 26² are worse than both (0.22, 0.13). pqpd
#: prefers less smoothing than hd did: λ ∈ (0.5, 1) against (2, 4) lowers the held-out rel RMS
#: on all of CURET 1, 11, 16, 36, 41, 51 (e.g. 16: 0.062 → 0.057, 51: 0.061 → 0.057, now below
#: hd's); (8, 16) raises it on all, (0.25, 0.5) on 4 of 6. Two values by two weights: 12 solves
#: per fit (the ≤ 0.4 setting had 15)
SCATTERED = {"layout": "pqpd", "map": "parabolic", "lam": "auto", "lam_grid": (0.5, 1.0), "cv": 3}
#: the interpolant pairs of a scattered fit: how many (seeded, uniform in solid angle), and the
#: grid of their total weight relative to the measurements'. Weight 0 (the measurements alone,
#: brdfactor ≤ 0.4) is left out: at 0.03 the held-out log RMSE is the same within ±0.002
#: (CURET 1, 12, 30 at λ = 3) and the sphere image, which shades the interpolant, is 4 dB closer
#: (1: 28.7 → 32.0 dB, 12: 29.1 → 33.1, 30: 36.9 → 41.4); above 0.1 the held-out error grows.
SCATTERED_PRIOR = {"pairs": 10_000, "weights": (0.03, 0.1)}
#: seed stream of the interpolant pairs
PRIOR_STREAM = 0x1A7
POLAR3 = ("polar", "polar_sqrt", "polar")  # p(θi, θo), q(θh), r(θd) of a polar pqpd
POLAR4 = ("polar", "polar_sqrt", "polar", "polar")  # p(θi), q(θh), r(θo), s(θd) of a polar pqrd


@dataclass(frozen=True)
class Candidate:
    """One configuration :func:`auto_fit` tries: a label and its :class:`FitConfig` fields."""

    label: str
    options: dict

    def storage_bytes(self) -> int:
        return storage_bytes(self.options["layout"], self.options["map"], self.options["resolution"],
                             self.options.get("kd", False))


def storage_bytes(layout, maps, resolution, kd: bool = False) -> int:
    """Exact 8-bit (log8) storage of a model of this shape, as
    :meth:`~brdfactor.factor.model.FactoredBRDF.storage_bytes` counts it: RGB texels, α per term
    (3 float32), kd (3 float32), two log8 constants per texture (6 float32)."""
    prob = Problem.make(layout, maps, resolution)
    texels = sum(h * w for h, w in prob.sizes)
    lay = prob.layout
    return texels * 3 + 12 * lay.n_terms + (12 if kd else 0) + LOG8_PARAM_BYTES * lay.n_textures


def _largest(layout, maps, kd, budget, cap=None, fixed=None):
    """The largest resolution R (every texture R, or R for the 2-D ones with *fixed* for the
    polar ones) whose storage fits *budget*; None when even R = 4 does not."""
    def res(r):
        if fixed is None:
            return r
        return [fixed if get_map(m).dims == 1 else r for m in maps]

    lm = kd or get_layout(layout).n_terms > 1
    best = None
    for r in range(4, (cap or 1024) + 1):
        if storage_bytes(layout, maps, res(r), kd) > budget:
            break
        if lm and Problem.make(layout, maps, res(r)).n_unknowns > LM_MAX_UNKNOWNS:
            break
        best = res(r)
    return best


def candidates(isotropic: bool, budget: int = DEFAULT_BUDGET) -> list:
    """The candidates of a source (2-D products and sums for any; polar and hybrid models
    for isotropic ones), each at the largest resolution within *budget* bytes (module
    docstring); those that do not fit are left out. InputError when none fits."""
    specs = [("pqp", "parabolic", False, None, LAM_2D), ("hd", "concentric", False, None, LAM_2D)]
    if isotropic:  # polar factors, sums of them, and a polar term plus a 2-D hd term (φd)
        specs += [("pqpd", list(POLAR3), True, None, LAM_POLAR),
                  ("pqpd+pqpd", list(POLAR3) * 2, True, None, LAM_POLAR),
                  ("pqpd+pqpd+pqpd", list(POLAR3) * 3, True, None, LAM_POLAR),
                  # h polar: the 2-D texels all go to d(θd, φd) (RGL: 3-13 % lower error than a 2-D h)
                  ("pqpd+hd", list(POLAR3) + ["polar_sqrt", "concentric"], True, POLAR_MAX, LAM_2D),
                  # and two such hd terms (RGL: 3-6 % lower again, 26² d maps)
                  ("pqpd+hd+hd", list(POLAR3) + ["polar_sqrt", "concentric"] * 2, True, POLAR_MAX, LAM_2D),
                  # the same with separate p(θi), r(θo): measured tables need not be reciprocal
                  # (RGL chm_mint: RMS of ½ log f(ωi, ωo)/f(ωo, ωi) is 0.52, 0.27 of it left after a
                  # g(θi) − g(θo) term); held-out log RMSE 0.462 → 0.393 at 24² d maps
                  ("pqrd+hd+hd", list(POLAR4) + ["polar_sqrt", "concentric"] * 2, True, POLAR_MAX, LAM_2D)]
    else:  # 2-D maps only: kd and a second product
        specs += [("pqp", "parabolic", True, None, LAM_2D), ("pqp+pqp", "parabolic", True, None, LAM_2D)]
    out = []
    for layout, maps, kd, fixed, lam in specs:
        nt = get_layout(layout).n_textures
        maps = maps if isinstance(maps, list) else [maps] * nt
        polar = all(get_map(m).dims == 1 for m in maps)
        res = _largest(layout, maps, kd, budget, cap=POLAR_MAX if polar else None, fixed=fixed)
        if res is None:
            continue
        opts = {"layout": layout, "map": maps, "resolution": res if isinstance(res, list) else [res] * nt,
                "lam": lam, "kd": kd}
        out.append(Candidate(_label(layout, maps, opts["resolution"], kd), opts))
    if not out:
        smallest = min(storage_bytes("pqp", "parabolic", 4), storage_bytes("pqpd", list(POLAR3), 4, True))
        raise InputError(f"budget {budget} B is below the smallest representable model ({smallest} B)")
    return out


def _label(layout, maps, res, kd) -> str:
    sizes = []
    for m, r in zip(maps, res):
        sizes.append(f"{r}" if get_map(m).dims == 1 else f"{r}²")
    kinds = sorted({get_map(m).map_name for m in maps})
    return f"{'kd + ' if kd else ''}{layout} [{' '.join(sizes)}] ({', '.join(kinds)})"


def _selection_sets(src, seed: int, progress: bool, n_pairs: int = SELECT_PAIRS, pairs: str = "uniform"):
    """(train SampleSet, held-out SampleSet) of the selection (module docstring); random
    pairs drawn as the final fit's (*pairs*)."""
    rng = np.random.default_rng([int(seed), 21])
    ss = src.samples() if (src.measured and src.sample_fit) else None
    if ss is None:
        wi, wo, weight = draw_pairs(n_pairs, pairs, rng)
        ss = SampleSet(wi, wo, eval_chunked(src, wi, wo, progress, "selection pairs"), weight=weight)
    n = len(ss)
    order = rng.permutation(n)
    cut = int(SELECT_TRAIN * n)
    parts = []
    for rows in (np.sort(order[:cut]), np.sort(order[cut:])):
        parts.append(SampleSet(ss.wi[rows], ss.wo[rows], ss.f[rows], ss.valid[rows],
                               None if ss.weight is None else ss.weight[rows]))
    return parts[0], parts[1]


def _score(fac, held) -> dict:
    f_hat = fac.eval(held.wi, held.wo, check=False, quantize=fac.storage_8bit)
    return error_metrics(f_hat, held.f, held.valid, held.wi, held.wo)


def auto_fit(src, config: FitConfig | None = None, *, budget: int = DEFAULT_BUDGET, samples=None,
             progress: bool = True, candidates_=None, select_pairs: int = SELECT_PAIRS):
    """Fit every candidate within *budget* bytes, keep the one of least held-out log RMSE,
    refit it on the fit's samples (module docstring).

    Parameters
    ----------
    src : BRDFSource
    config : FitConfig, optional
        Options of the final fit (seed, samples, validation, weights, ...); its layout, maps,
        resolutions, λ and kd are chosen here.
    budget : int
        Bytes of 8-bit storage the model may take.
    samples : None, int or SampleSet
        The final fit's samples (as :func:`brdfactor.factor.fit.fit`).
    candidates_ : list of Candidate, optional
        Instead of :func:`candidates`.
    select_pairs : int
        Pairs of the held-out selection of an unmeasured source (:data:`SELECT_PAIRS`, at most
        the fit's sample count when one is given).

    Returns
    -------
    FactoredBRDF
        With ``meta["auto"]``: the budget, each candidate's label, options, storage, held-out
        errors and time, the selected label and why.
    """
    config = config or FitConfig()
    budget = int(budget)
    if is_scattered(src):
        return fit_scattered(src, config, samples=samples, progress=progress, budget=budget)
    cands = candidates_ if candidates_ is not None else candidates(bool(src.isotropic), budget)
    if isinstance(samples, (int, np.integer)) and not isinstance(samples, bool):
        select_pairs = min(int(select_pairs), int(samples))  # a small fit selects on as few pairs
    elif samples is None and config.samples:
        select_pairs = min(int(select_pairs), int(config.samples))
    if config.pairs is None:  # the highlight sampled (a sharp one is otherwise left to smoothness)
        config = config.replace(pairs=AUTO_PAIRS)
    train, held = _selection_sets(src, config.seed, progress, int(select_pairs), config.pairs)
    models = {}

    def one(cand):
        t0 = time.perf_counter()
        m = fit(src, config.replace(validation=0, cv=None, samples=None, steps=min(config.steps, SELECT_STEPS),
                                    **cand.options), samples=train, progress=False)
        e = _score(m, held)
        models[cand.label] = m
        return {"label": cand.label, "options": cand.options, "storage_bytes": m.storage_bytes(8),
                "log_rmse": e["log_rmse"], "rel_rms": e["rel_rms"], "rel_rms_trim": e["rel_rms_trim"],
                "time_s": time.perf_counter() - t0}

    with progress_bar(progress, len(cands), "choosing a model (held-out)") as bar, \
            ThreadPoolExecutor(THREADS) as pool:
        rows = []
        for row in pool.map(one, cands):  # in candidate order: the same choice on any thread count
            rows.append(row)
            bar.update(1)
    win = min(range(len(rows)), key=lambda i: rows[i]["log_rmse"])
    final = config.replace(**cands[win].options)
    final = final.replace(lam=refit_lambda(final.lam, len(train), expected_rows(src, samples, final)))
    warm = is_sum(final) and WARM_START
    if warm:  # LM from the selection's solution: fewer steps than from the homomorphic start
        final = final.replace(steps=min(final.steps, REFIT_STEPS))
    fac = fit(src, final, samples=samples, progress=progress, start=models[rows[win]["label"]] if warm else None)
    ranked = sorted(rows, key=lambda r: r["log_rmse"])
    runner = ranked[1] if len(ranked) > 1 else None
    why = (f"{rows[win]['label']}: least held-out log RMSE ({rows[win]['log_rmse']:.4g}, 8-bit) of {len(rows)} "
           f"candidates within "
           f"{budget} B" + (f"; next: {runner['label']} ({runner['log_rmse']:.4g})" if runner else ""))
    fac.meta["auto"] = {"budget": budget, "candidates": rows, "selected": rows[win]["label"], "why": why,
                        "selection": f"{len(train)} fit / {len(held)} held-out samples (seeded, independent of "
                                     "the validation)"}
    return fac


def refit_lambda(lam: float, selection_rows: int, final_rows: int) -> float:
    """λ of the winner's refit: its selection λ × (selection rows / final rows), at most 1×.

    The fit's smoothness term grows with the data weight (``lam_scaling``), so this keeps the
    absolute weight λ was selected at: more samples need less smoothing, not the same share
    of it. RGL chm_mint (32,000 selection rows, 200,000 final; kd + pqpd+hd+hd): validation log
    RMSE 0.481 / 0.414 / 0.403 / 0.400 at λ = 0.1 / 0.01 / 0.001 / 1e-4 in the final fit, while
    the selection split itself prefers 0.01 to 1e-4 (0.462 against 0.467).
    """
    return float(lam) * min(1.0, int(selection_rows) / max(int(final_rows), 1))


def _interpolant_options(src) -> dict:
    """The parameters of *src*'s own interpolant (:class:`ScatteredInterpolant`), so the prior
    of a fit is the interpolant a user of the source sees; else the defaults."""
    it = getattr(type(src), "interpolant", None)
    opts = {"reciprocal": bool(getattr(src, "reciprocal", True)), "isotropic": bool(getattr(src, "isotropic", False))}
    if it is not None:
        try:
            got = src.interpolant
        except Exception:  # noqa: BLE001 - a source without a usable interpolant: the defaults
            got = None
        if isinstance(got, ScatteredInterpolant):
            opts.update(k=got.k, power=got.power, reciprocal=got.reciprocal, isotropic=got.isotropic)
    return opts


def interpolant_prior(ss: SampleSet, groups, wi, wo, **interp):
    """``prior(rows) -> Samples``: the pairs ``wi, wo`` valued by the :class:`ScatteredInterpolant`
    of the measurements ``ss`` of the fit rows *rows* (their measurement indices in *groups*)
    only, unit weight where the value is > 0 (log values, as the fit's rows)."""
    groups = np.asarray(groups)

    def prior(rows):
        idx = np.unique(groups[np.asarray(rows)])
        f = ScatteredInterpolant(ss.wi[idx], ss.wo[idx], ss.f[idx], ss.valid[idx], **interp)(wi, wo)
        ok = np.isfinite(f) & (f > 0)
        return Samples(wi, wo, np.log(np.where(ok, f, 1.0)), ok.astype(np.float64), None)

    return prior


def scattered_resolution(budget: int, cap: int | None = None) -> int:
    """The resolution of :func:`fit_scattered`'s model within *budget* bytes (at most *cap*);
    an :class:`InputError` naming the smallest such model's bytes when *budget* is below it."""
    res = _largest(SCATTERED["layout"], SCATTERED["map"], False, int(budget), cap=cap)
    if res is None:
        raise InputError(f"budget {int(budget)} B is below the smallest {SCATTERED['layout']} model of scattered "
                         f"measurements ({storage_bytes(SCATTERED['layout'], SCATTERED['map'], 4)} B)")
    return res


def fit_scattered(src, config: FitConfig | None = None, *, samples=None, progress: bool = True,
                  budget: int = DEFAULT_BUDGET, prior_pairs: int | None = None, weights=None, lam_grid=None):
    r"""``fit --auto`` of scattered measurements (:data:`SCATTERED`): the pqpd product, at the
    largest resolution within *budget* (and at most ``config.resolution``), fitted to the
    measurements plus :data:`SCATTERED_PRIOR` ``pairs`` pairs of their interpolant, whose total
    weight is a fraction *w* of the measurements' — so away from the measurements the model
    follows the interpolant (as the separable baselines, fitted to the interpolant on their
    grid, do) only as far as that helps on held-out measurements: λ × *w* by ``cv``-fold CV on
    the measurements, each fold's pairs valued by the interpolant of its training rows alone
    (:func:`brdfactor.factor.cv.select_prior`). The validation (``validation`` or ``cv``) is the
    K-fold held-out error of the same refits (K = ``cv`` or 5).
    """
    config = (config or FitConfig()).replace(**SCATTERED)
    config = config.replace(resolution=scattered_resolution(budget, cap=int(np.max(config.resolution))))
    t0 = time.perf_counter()
    n_pairs = int(SCATTERED_PRIOR["pairs"] if prior_pairs is None else prior_pairs)
    weights = tuple(SCATTERED_PRIOR["weights"] if weights is None else weights)
    lam_grid = tuple(config.lam_grid if lam_grid is None else lam_grid)
    ss = samples if isinstance(samples, SampleSet) else src.samples()
    problem = Problem.make(config.layout, config.map, config.resolution)
    data = prepare(src, ss, config, progress=False)
    rng = np.random.default_rng([int(config.seed), PRIOR_STREAM])
    pwi, pwo = sample_pairs(n_pairs, "uniform", rng)
    prior = interpolant_prior(ss, data.samples.group, pwi, pwo, **_interpolant_options(src))
    build = _Builder(f"{src.name} ({problem.layout.name})", config.model_interpolation)
    k = int(config.cv or 3)
    with progress_bar(progress, k * len(lam_grid) * len(weights), "choosing λ and the interpolant weight (CV)") as bar:
        lam, w, rep = select_prior(problem, data.samples, prior, lam_grid, weights, k, config.seed, build, bar)
    t_sel = time.perf_counter() - t0
    final = config.replace(lam=lam, validation=0, cv=None)
    if w > 0:  # the measurements and the pairs of the interpolant of all of them, as one weighted set
        ps = prior(np.arange(len(data.samples)))
        m = data.samples
        n_meas_w = float(np.mean(m.weight_total))
        scale = w * n_meas_w / float(np.mean(ps.weight_total))
        # the fit's rows: measurement weights as the measurement fit gave them (copies included)
        fwi = np.vstack([m.wi, ps.wi])
        fwo = np.vstack([m.wo, ps.wo])
        ff = np.vstack([np.where(m.c > 0, np.exp(m.b), np.nan), np.where(ps.c > 0, np.exp(ps.b), np.nan)])
        fvalid = np.vstack([m.c > 0, ps.c > 0])
        fw = np.concatenate([m.c.max(axis=1), np.full(len(ps), scale)])
        both = SampleSet(fwi, fwo, ff, fvalid, fw)
        fac = fit(src, final.replace(weights="solid-angle", rotate=False), samples=both, progress=progress)
    else:
        fac = fit(src, final, samples=samples if isinstance(samples, SampleSet) else None, progress=progress)
    fac.meta["lam_requested"] = "auto"
    if w > 0:  # describe the measurements (the pairs are in meta["auto"]["prior"]); errors on them only
        fac.meta.update(origin=f"{data.origin} + {n_pairs} interpolant pairs", samples=int(data.n_samples),
                        weights=config.weights, weights_how=f"{data.weights_how}; the pairs {w:g} × their total")
        fac.meta["errors"]["fit"] = _fit_sample_errors(fac, data, config.seed)
    if config.validation or config.cv:
        kv = int(config.cv or 5)
        vrep = cross_validate(problem, data.samples, [lam], kv, config.seed, build,
                              refit=prior_refit(problem, data.samples, prior, w, build))
        fac.meta["errors"]["validation"] = {"float": vrep["errors"][0],
                                            "kind": f"{kv}-fold held-out measurements (each refit with the "
                                                    "interpolant of its training folds)"}
    fac.meta["cv"] = {**{k_: v for k_, v in rep.items() if k_ != "errors"}, "at_best": rep["errors"]}
    sizes = " ".join(f"{h}²" if h == w_ else f"{h}×{w_}" for h, w_ in problem.sizes)
    sel = f"{config.layout} [{sizes}] + interpolant pairs (w = {w:g}, λ = {lam:g})"
    fac.meta["auto"] = {"budget": budget, "candidates": [], "selected": sel,
                        "why": f"scattered measurements: the {config.layout} product fitted to them and {n_pairs} "
                               f"pairs of their interpolant at weight {w:g} of theirs; λ and w by {k}-fold CV on "
                               "the measurements "
                               f"(held-out log RMSE {rep['errors']['log_rmse']:.4g})",
                        "prior": {"pairs": n_pairs, "weight": w, "weights": list(weights), "lam": lam,
                                  "interpolant": _interpolant_options(src), "select_s": t_sel}}
    return fac


def candidate_table(auto_meta: dict) -> str:
    """The candidates of ``meta["auto"]`` as a text table (the CLI prints it)."""
    rows = auto_meta.get("candidates") or []
    if not rows:
        return f"  {auto_meta.get('selected')}: {auto_meta.get('why')}"
    w = max(len(r["label"]) for r in rows)
    lines = [f"  {'candidate':{w}s}  {'bytes':>6s}  {'log RMSE':>9s}  {'rel RMS':>8s}  {'time':>6s}"]
    for r in sorted(rows, key=lambda r: r["log_rmse"]):
        mark = " <- chosen" if r["label"] == auto_meta["selected"] else ""
        lines.append(f"  {r['label']:{w}s}  {r['storage_bytes']:6d}  {r['log_rmse']:9.4f}  {r['rel_rms']:8.4f}  "
                     f"{r['time_s']:5.1f}s{mark}")
    lines.append(f"  why: {auto_meta['why']}")
    return "\n".join(lines)
