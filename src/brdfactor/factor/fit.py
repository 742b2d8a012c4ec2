r"""Fitting a factored BRDF: homomorphic factorization (McCool, Ang & Ahmad 2001).

.. math:: f(\omega_i, \omega_o) \approx \alpha \prod_j T_{t(j)}(\pi_j(\omega_i, \omega_o))
   \quad\Longrightarrow\quad \log f = \log\alpha + \sum_j \log T_{t(j)}(\pi_j)

is linear least squares in the log texel values (:mod:`brdfactor.factor.system`),
regularised by √λ-weighted Laplacian rows and gauge rows
(:mod:`brdfactor.factor.smoothness`), solved per colour channel with a shared
matrix (:mod:`brdfactor.factor.solvers`). Afterwards every texture is divided by
its maximum (per channel) and the scales are folded into α, so texels lie in (0, 1].

Samples
-------
* measured sources (``source.measured`` with ``source.samples()``): the measurements
  themselves, not resampled. For an *isotropic* measured source each measurement
  is rotated about the normal by a seeded random angle (the value is unchanged by
  isotropy); sets smaller than :data:`ROTATE_ROWS` rows are repeated with
  independent rotations (up to 64 copies, weights divided by the copy count) so
  the maps see the rotational symmetry — a MERL grid (φh = 0 only) would otherwise
  leave q known on one line. ``rotate=False`` turns this off.
* analytic sources, measured sources whose ``eval`` stands for a denser measurement
  than their listed points (``source.sample_fit`` False: RGL), or ``samples=N``: N pairs of directions, each uniform in solid
  angle on the hemisphere (``directions.sample_pairs(N, "uniform", seed)``),
  evaluated from the source; default :data:`DEFAULT_SAMPLES`. A
  :class:`~brdfactor.base.source.SampleSet` may also be passed as ``samples`` (it is
  then treated like measurements, rotated if the source is isotropic), or as the
  source itself (a bare set: validated by cross-validation only).

Weights (per sample, normalised to mean 1)
------------------------------------------
``uniform``      1 (the paper);
``solid-angle``  ``SampleSet.weight`` when the data give one; for pairs drawn
                 uniformly in solid angle 1 (exact); otherwise an estimate
                 ∝ r₈⁴, r₈ the distance to the 8th nearest other sample in the
                 (ωi, ωo) ∈ R⁶ embedding (the local 4-D cell volume);
``cosine``       cosθi·cosθo (the weight a rendered pixel gives the error).

Invalid values (zero, negative, NaN, or ``SampleSet.valid`` False) are masked per
channel (``invalid="mask"``: weight 0 in that channel only) or, with
``invalid="floor"``, replaced by :data:`FLOOR_REL` × the channel's median valid value.
Rows invalid in every channel are dropped before the fit (they carry no data);
``meta["invalid_counts"]`` counts NaN, negative and zero values and the total.

Errors (``meta["errors"]``, :mod:`brdfactor.factor.metrics`, float and 8-bit)
------------------------------------------------------------------------------
``fit``: on the fit samples (a seeded subset of at most :data:`METRIC_ROWS`).
``validation``: on ``validation`` fresh random pairs evaluated from the source for
analytic and dense sources; scattered measurements (fewer than
:data:`SCATTERED_MAX`) are validated on held-out samples instead (K-fold, K = ``cv``
or 5: each value predicted by the model fitted without its fold).

Optional Gauss–Newton refinement (``refine=k``, :mod:`brdfactor.factor.refine`) then
fits the renderer's product of bilinear lookups instead of the log-linear
surrogate: exact recovery of planted products (the surrogate alone is biased by the
difference between interpolating logs and values), 10–20 % lower error on analytic
and measured BRDFs at 32², at about 4× the time of the plain fit — off by default.
"""
from __future__ import annotations

import time

import numpy as np

from ..base.source import BRDFSource, SampleSet
from ..directions.sampling import sample_pairs
from ..errors import FitError, InputError, unknown_choice
from .metrics import errors as error_metrics
from .model import INTERPOLATIONS, FactoredBRDF
from .smoothness import Regulariser
from .solvers.base import get_solver
from .system import Problem, Samples

#: random pairs drawn for analytic sources when ``samples`` is None
DEFAULT_SAMPLES = 200_000
#: floor of ``invalid="floor"``, relative to the channel's median valid value
FLOOR_REL = 1e-3
#: isotropic measured sets are repeated with rotations up to this many rows
ROTATE_ROWS = 20_000
#: metrics on the fit samples use at most this many (a seeded subset)
METRIC_ROWS = 50_000
#: scattered (measured) data with fewer samples than this is validated by CV
SCATTERED_MAX = 50_000
WEIGHTS = ("uniform", "solid-angle", "cosine")
INVALID = ("mask", "floor")


def _bar(progress, total, desc):
    if not progress:
        return None
    from tqdm.auto import tqdm
    return tqdm(total=total, desc=desc, unit="", leave=False, dynamic_ncols=True)


def _close(bar):
    if bar is not None:
        bar.close()


def _eval_chunked(src, wi, wo, progress, desc="evaluating source"):
    n = wi.shape[0]
    out = np.empty((n, 3))
    bar = _bar(progress and n > 100_000, n, desc)
    step = 1 << 17
    for s in range(0, n, step):
        out[s:s + step] = src.eval(wi[s:s + step], wo[s:s + step], check=False)
        if bar is not None:
            bar.update(min(step, n - s))
    _close(bar)
    return out


def _gather(src, samples, seed, progress):
    """-> SampleSet, origin ("measurements" | "random pairs" | "given")"""
    if isinstance(samples, SampleSet):
        return samples, "given"
    if samples is None and getattr(src, "measured", False) and getattr(src, "sample_fit", True):
        s = src.samples()
        if s is not None:
            return s, "measurements"
    n = DEFAULT_SAMPLES if samples is None else int(samples)
    if n <= 0:
        raise FitError(f"samples must be a positive count, got {samples}")
    wi, wo = sample_pairs(n, "uniform", np.random.default_rng([int(seed), 1]))
    f = _eval_chunked(src, wi, wo, progress)
    return SampleSet(wi, wo, f, weight=np.ones(n)), "random pairs"


def _solid_angle_estimate(wi, wo):
    from scipy.spatial import cKDTree

    x = np.hstack([wi, wo])
    k = min(9, x.shape[0])
    d, _ = cKDTree(x).query(x, k=k)
    r = d[:, -1]
    r = np.where(r > 0, r, np.median(r[r > 0]) if np.any(r > 0) else 1.0)
    return r ** 4


def _weights(kind, ss, origin):
    n = len(ss)
    if kind == "uniform":
        w = np.ones(n)
        how = "uniform"
    elif kind == "solid-angle":
        if ss.weight is not None and origin != "random pairs":
            w, how = np.asarray(ss.weight, dtype=np.float64), "data"
        elif origin == "random pairs":
            w, how = np.ones(n), "uniform pairs (exact)"
        else:
            w, how = _solid_angle_estimate(ss.wi, ss.wo), "8-NN estimate"
    elif kind == "cosine":
        w = np.clip(ss.wi[:, 2], 0, 1) * np.clip(ss.wo[:, 2], 0, 1)
        how = "cos_i cos_o"
    else:
        raise unknown_choice("weights", kind, WEIGHTS)
    w = np.where(np.isfinite(w) & (w > 0), w, 0.0)
    if w.sum() <= 0:
        raise FitError(f"{kind} weights are zero for every sample")
    return w * (np.count_nonzero(w) / w.sum()), how


def _rotate(wi, wo, copies, rng):
    """*copies* copies of the pairs, each rotated about the normal by a random angle."""
    n = wi.shape[0]
    phi = rng.random(n * copies) * 2 * np.pi
    m = phi.shape[0]
    out = [np.empty((m, 3)), np.empty((m, 3))]
    trig = [None, None]
    step = 1 << 15

    def rot(k):
        # cos (k = 0) and sin (k = 1) on one thread each, then wi (0) and wo (1);
        # elementwise, in cache-sized blocks: the same numbers on any thread
        trig[k] = (np.cos if k == 0 else np.sin)(phi)
        return k

    def apply(k):
        v = (wi, wo)[k]
        if copies > 1:
            v = np.tile(v, (copies, 1))
        c, s = trig
        o = out[k]
        t = np.empty(step)
        for a in range(0, m, step):
            b = min(a + step, m)
            x, y = v[a:b, 0], v[a:b, 1]
            tt = t[:b - a]
            np.multiply(c[a:b], x, out=o[a:b, 0])
            np.multiply(s[a:b], y, out=tt)
            o[a:b, 0] -= tt
            np.multiply(s[a:b], x, out=o[a:b, 1])
            np.multiply(c[a:b], y, out=tt)
            o[a:b, 1] += tt
            o[a:b, 2] = v[a:b, 2]
        return k

    if m < 4 * step:
        for k in (0, 1):
            rot(k)
        for k in (0, 1):
            apply(k)
    else:  # numpy's loops release the GIL: two threads, fixed work each
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(2) as ex:
            list(ex.map(rot, (0, 1)))
            list(ex.map(apply, (0, 1)))
    return out[0], out[1]


class SampleSource(BRDFSource):
    """A bare :class:`SampleSet` as a measured source (no evaluation away from it)."""

    measured = True
    isotropic = False

    def __init__(self, ss: SampleSet, name: str = "samples"):
        self._ss = ss
        self.name = name

    def samples(self):
        return self._ss

    def _eval(self, wi, wo):
        raise InputError(f"{self.name}: a bare sample set cannot be evaluated at new directions")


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


def fit(source, *, layout="pqp", map="parabolic", resolution=32, lam=0.1, solver="fast", samples=None,
        weights="uniform", cv=None, seed=0, invalid="mask", validation=100_000, progress=True,
        rotate=True, tol=1e-10, lam_grid=None, refine=0, interpolation=None) -> FactoredBRDF:
    r"""Factor a BRDF into positive texture maps (McCool, Ang & Ahmad 2001).

    Parameters
    ----------
    source : BRDFSource or spec
        Anything :func:`brdfactor.open_source` accepts.
    layout : str or Layout
        ``"pqp"`` (p(ωi) q(h) p(ωo), default), ``"pqr"``, ``"hd"``, ...
    map : str or HemisphereMap, or a list (one per texture)
        Hemisphere map (default parabolic, shrink 7/8).
    resolution : int, (H, W), or a list of them (one per texture)
    lam : float or "auto"
        Dimensionless smoothness weight λ (scaled by the data weight per texel, see
        :mod:`brdfactor.factor.smoothness`); ``"auto"`` picks it by K-fold CV over
        :data:`brdfactor.factor.cv.LAM_GRID` (or ``lam_grid``), K = ``cv`` or 5.
    solver : {"fast", "qmr", "lsmr"}
    samples : None, int or SampleSet
        See the module doc (default: the measurements, or 200 000 random pairs).
    weights : {"uniform", "solid-angle", "cosine"}
    cv : int, optional
        K: report K-fold cross-validated errors (``meta["cv"]``).
    seed : int
        Seeds sampling, rotations and folds: the same seed gives the same bytes.
    invalid : {"mask", "floor"}
    validation : int
        Fresh random pairs for the validation errors (analytic / dense sources);
        scattered measured data (< 50 000 samples) are validated on held-out
        samples by 5-fold (or ``cv``-fold) cross-validation instead. 0 skips it.
    progress : bool
        tqdm bars on the long steps.
    rotate : bool
        Rotational augmentation of isotropic measured data (module doc).
    tol : float
        Relative residual at which the solvers stop.
    refine : int
        Gauss–Newton steps fitting a *linear*-interpolation model's product of
        bilinear lookups instead of the log-linear surrogate
        (:mod:`brdfactor.factor.refine`); 0 (default) keeps the least-squares solution.
    interpolation : {None, "log", "linear"}
        How the model's lookups combine their taps (:mod:`brdfactor.factor.model`).
        ``"log"`` (default when ``refine`` is 0): geometric, exactly the model the
        linear system solves (stored and rendered as ``log8``). ``"linear"`` (default
        with ``refine``): the 2001 paper's texture-value filtering, for which the
        least-squares solution is a surrogate.

    Returns
    -------
    FactoredBRDF
        ``meta`` holds source, λ, sample counts, solver diagnostics, times, errors
        (fit samples and validation; float and 8-bit) and invalid counts.

    Raises
    ------
    FitError
        No sample, no valid value (in some channel), zero weights.
    """
    from ..registry import open_source

    t_start = time.perf_counter()
    src = SampleSource(source) if isinstance(source, SampleSet) else open_source(source)
    solver_mod = get_solver(solver)
    if invalid not in INVALID:
        raise unknown_choice("invalid", invalid, INVALID)
    if weights not in WEIGHTS:
        raise unknown_choice("weights", weights, WEIGHTS)
    if not (lam == "auto" or (np.isscalar(lam) and float(lam) >= 0)):
        raise InputError(f"lam must be a number >= 0 or 'auto', got {lam!r}")
    if interpolation is None:
        interpolation = "linear" if refine else "log"
    if interpolation not in INTERPOLATIONS:
        raise unknown_choice("interpolation", interpolation, INTERPOLATIONS)
    if refine and interpolation == "log":
        raise FitError("refine fits the linear-interpolation product; with interpolation='log' the "
                       "least-squares solution is already exact (use refine=0, or interpolation='linear')")
    problem = Problem.make(layout, map, resolution)
    times = {}

    # -- samples --
    t0 = time.perf_counter()
    ss, origin = _gather(src, samples, seed, progress)
    times["samples_s"] = time.perf_counter() - t0
    n_meas = len(ss)
    if n_meas == 0:
        raise FitError(f"{src.name}: the sample set is empty")
    f = np.asarray(ss.f, dtype=np.float64)
    valid = np.asarray(ss.valid, dtype=bool) & np.isfinite(f) & (f > 0)
    counts = {"samples": int(n_meas), "nan": int(np.count_nonzero(~np.isfinite(f))),
              "negative": int(np.count_nonzero(f < 0)), "zero": int(np.count_nonzero(f == 0)),
              "invalid_total": int(np.count_nonzero(~valid)),
              "invalid_per_channel": [int(valid.shape[0] - np.count_nonzero(valid[:, ch]))
                                      for ch in range(valid.shape[1])]}
    if not valid.any():
        raise FitError(f"{src.name}: no valid sample (all {n_meas} values are zero, negative or NaN)")
    if invalid == "floor":
        floor = np.array([FLOOR_REL * np.median(f[valid[:, ch], ch]) if valid[:, ch].any() else np.nan
                          for ch in range(3)])
        if np.isnan(floor).any():
            raise FitError(f"{src.name}: channel {'RGB'[int(np.flatnonzero(np.isnan(floor))[0])]} "
                           "has no valid value to set a floor from")
        f = np.where(valid, f, floor)
        counts["floored"] = counts["invalid_total"]
        counts["floor"] = floor.tolist()
        valid = np.ones_like(valid)
    for ch in range(3):
        if not valid[:, ch].any():
            raise FitError(f"{src.name}: channel {'RGB'[ch]} has no valid value "
                           f"(all zero, negative or NaN); use invalid='floor'")
    w, w_how = _weights(weights, ss, origin)
    wi, wo = np.asarray(ss.wi, dtype=np.float64), np.asarray(ss.wo, dtype=np.float64)
    group = np.arange(n_meas)
    # rows with no valid channel carry nothing (counted above); column by column
    # (reductions over the 3-wide row axis are slow)
    use = np.logical_or.reduce([valid[:, ch] for ch in range(valid.shape[1])]) & (w > 0)
    if not use.all():
        keep = np.flatnonzero(use)
        wi, wo, f, valid, w, group = (np.take(a, keep, axis=0) for a in (wi, wo, f, valid, w, group))
        del keep
    if not all(valid[:, ch].any() for ch in range(valid.shape[1])):
        raise FitError(f"{src.name}: every valid value has zero weight under weights={weights!r}")
    copies = 1
    if rotate and origin != "random pairs" and getattr(src, "isotropic", False):
        copies = int(min(64, max(1, -(-ROTATE_ROWS // len(wi)))))
        wi, wo = _rotate(wi, wo, copies, np.random.default_rng([int(seed), 2]))
        if copies > 1:
            f, valid, w, group = (np.tile(f, (copies, 1)), np.tile(valid, (copies, 1)),
                                  np.tile(w, copies) / copies, np.tile(group, copies))
    b = np.log(np.where(valid, f, 1.0))
    c = w[:, None] * valid
    data = Samples(wi, wo, b, c, group)
    scattered = origin != "random pairs" and n_meas < SCATTERED_MAX

    def make_reg(p, lam_value=None):
        return Regulariser(p, lam_used if lam_value is None else lam_value, float(np.mean(data.weight_total)))

    def build(p, X, observed, meta=None):
        return build_model(p, X, observed, meta=meta, name=f"{src.name} ({problem.layout.name})",
                           interpolation=interpolation)

    # -- λ --
    cv_report = None
    t0 = time.perf_counter()
    if lam == "auto":
        from .cv import LAM_GRID, select_lambda
        grid = lam_grid or LAM_GRID
        k = int(cv or 5)
        bar = _bar(progress, k * len(grid), "choosing λ by CV")
        lam_used, cv_report = select_lambda(problem, data, k, seed, build, grid, bar)
        _close(bar)
    else:
        lam_used = float(lam)
    times["lambda_s"] = time.perf_counter() - t0

    # -- solve --
    t0 = time.perf_counter()
    total = len(data) if solver == "fast" else 3
    bar = _bar(progress, total, f"fitting ({solver})")
    X, result = solver_mod.solve(problem, data, make_reg, tol=tol, progress=bar)
    _close(bar)
    times["solve_s"] = time.perf_counter() - t0
    if not np.all(np.isfinite(X)):
        raise FitError(f"{src.name}: the {solver} solver produced non-finite values")
    if refine:
        from .refine import gauss_newton
        X, gn = gauss_newton(problem, data, make_reg(problem), X, steps=int(refine))
        result.info["gauss_newton"] = gn
        times["refine_s"] = gn["time_s"]
    observed = result.info.pop("observed", None)
    if observed is None:
        from .system import taps
        observed = np.zeros(problem.n_unknowns, dtype=bool)
        for s in range(0, len(data), 1 << 16):
            idx, _w = taps(problem, data.wi[s:s + 65536], data.wo[s:s + 65536])
            keep = (data.c[s:s + 65536] > 0).any(axis=1)
            observed[idx[:, keep].ravel()] = True
    fac = build(problem, X, observed)

    # -- errors --
    t0 = time.perf_counter()
    rng = np.random.default_rng([int(seed), 3])
    rows = np.arange(len(data)) if len(data) <= METRIC_ROWS else np.sort(rng.choice(len(data), METRIC_ROWS, False))
    fs = data.subset(rows)
    f_ref = np.where(fs.c > 0, np.exp(fs.b), np.nan)
    err = {"fit": {"float": error_metrics(fac.eval(fs.wi, fs.wo, check=False), f_ref, fs.c > 0, fs.wi, fs.wo),
                   "8bit": error_metrics(fac.eval(fs.wi, fs.wo, check=False, quantize=fac.storage_8bit), f_ref,
                                           fs.c > 0, fs.wi, fs.wo)}}
    if scattered and (validation or cv):
        from .cv import cross_validate
        rep = cross_validate(problem, data, [lam_used], int(cv or 5), seed, build)
        err["validation"] = {"float": rep["errors"][0], "kind": f"{rep['k']}-fold held-out samples"}
    elif validation and isinstance(src, SampleSource):
        err["validation"] = None  # a bare sample set cannot be evaluated elsewhere
    elif validation:
        vwi, vwo = sample_pairs(int(validation), "uniform", np.random.default_rng([int(seed), 4]))
        vf = _eval_chunked(src, vwi, vwo, progress, "validation")
        from .metrics import evaluate
        err["validation"] = evaluate(fac, vwi, vwo, vf)
        err["validation"]["kind"] = f"{int(validation)} fresh random pairs"
    if cv and not scattered:
        from .cv import cross_validate
        rep = cross_validate(problem, data, [lam_used], int(cv), seed, build)
        cv_report = cv_report or {}
        cv_report["at_lam"] = rep["errors"][0]
    times["errors_s"] = time.perf_counter() - t0
    times["total_s"] = time.perf_counter() - t_start

    fac.meta.update({
        "source": src.name, "origin": origin, "layout": problem.layout.name,
        "maps": [m.spec() for m in problem.maps], "resolutions": [list(s) for s in problem.sizes],
        "lam": lam_used, "lam_requested": lam, "lam_scaling": "lam * total data weight / texels",
        "solver": solver, "weights": weights, "weights_how": w_how, "invalid": invalid,
        "seed": int(seed), "refine": int(refine), "interpolation": interpolation, "samples": int(n_meas), "rows": int(len(data)), "rotation_copies": copies,
        "invalid_counts": counts, "errors": err, "times": times, "solve": result.to_dict(),
        "cv": _strip(cv_report),
    })
    return fac


def _strip(rep):
    if rep is None:
        return None
    return {k: v for k, v in rep.items()}
