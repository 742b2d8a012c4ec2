r"""``brdfactor bench fit``: the ``fast`` solver against the 2001 paper's ``qmr`` path.

On the 1 458 000 direction pairs of the MERL grid (:func:`brdfactor.directions.merl_grid`,
each pair rotated about the normal by a seeded random angle — the fit's isotropic
augmentation) of a Neural-BRDF MERL material (gold-paint by default; a GGX model
when the ``.h5`` file or h5py is absent — the output says which), RGB, the bench fits
pqp/parabolic textures at 32² and 64² with both solvers and reports side by side:

* wall time of the fit (sampling excluded: the source is evaluated once beforehand
  and timed separately; validation error evaluation is excluded too); ``fast`` runs
  are repeated ``--repeat`` times and the fastest kept (the others are in the JSON),
  ``qmr`` runs once;
* peak memory: ``tracemalloc`` peak of the allocations made during the fit (NumPy
  buffers are traced; LAPACK/SuperLU workspaces and the input samples are not),
  plus the growth of the process's maximum RSS (``ru_maxrss``, which only rises:
  a lower bound for later runs);
* the validation error (relative RMS, 100 000 fresh random pairs evaluated from the
  source) of each fit, float and 8-bit;
* the scaling of ``fast`` with the number of samples (¼, ½ and all of the grid).

Samples are weighted by their MERL cell measure (``--weights solid-angle``, from
:func:`brdfactor.formats.merl2003.cell_weights`): the grid crowds θh near 0 and
reaches grazing θd, so uniform weights would fit those configurations at the cost of
the rest (validation error about 3.5× higher on uniform random pairs for gold-paint).

Targets: fast at 32² ≤ 1 s, at 64² ≤ 5 s, peak ≤ 1 GiB, time linear in samples,
≥ 10× faster than qmr at equal error.
"""
from __future__ import annotations

import gc
import resource
import time
import tracemalloc
from dataclasses import dataclass

import numpy as np

from ..base.source import SampleSet
from ..directions import merl_grid
from ..directions.sampling import sample_pairs
from ..factor.fit import fit
from ..factor.metrics import evaluate
from ..formats.merl2003 import cell_weights
from ..registry import open_source
from ..testing import shared_root

NAME = "fit"
HELP = "fast vs qmr (the 2001 paper's solver) on the MERL grid of a Neural-BRDF material"


def add_arguments(p):
    p.add_argument("--material", default="gold-paint", help="Neural-BRDF material of shared/data/merl-nbrdf")
    p.add_argument("--resolutions", default="32,64", help="texture sizes, comma separated")
    p.add_argument("--solvers", default="fast,qmr", help="solvers to compare, comma separated (fast and qmr give the ratio)")
    p.add_argument("--qmr-tol", type=float, default=1e-6, help="relative residual at which QMR stops")
    p.add_argument("--lam", type=float, default=0.1, help="dimensionless smoothness weight (default 0.1)")
    p.add_argument("--weights", default="solid-angle",
                   help="sample weights (default solid-angle: the MERL cell measure of formats.merl2003)")
    p.add_argument("--validation", type=int, default=100_000, help="fresh random pairs for the validation error")
    p.add_argument("--fraction", type=float, default=1.0, help="use this fraction of the grid (smoke runs)")
    p.add_argument("--no-scaling", action="store_true", help="skip the sample-count scaling runs")
    p.add_argument("--repeat", type=int, default=3,
                   help="time each fast run this many times and keep the fastest (shared machines)")


def _source(material):
    """The Neural-BRDF source, or a GGX stand-in; returns (source, description)."""
    path = shared_root() / "merl-nbrdf" / f"{material}.h5"
    if path.is_file():
        try:
            return open_source(str(path)), f"Neural-BRDF {material} ({path})"
        except Exception as exc:  # reader or h5py missing: fall back, say so
            reason = f"{type(exc).__name__}: {exc}"
    else:
        reason = f"{path} absent"
    return open_source("ggx"), f"GGX model (fallback: {reason})"


def _measure(fn, trace=True):
    gc.collect()
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    if trace:
        tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] if trace else 0
    if trace:
        tracemalloc.stop()
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return out, wall, peak, (rss1 - rss0) * 1024


@dataclass(frozen=True)
class _Bench:
    """What every timed fit shares: the source, the fit settings and the validation set."""

    src: object
    lam: float
    weights: str
    repeat: int
    vwi: np.ndarray
    vwo: np.ndarray
    vf: np.ndarray


def run(args) -> dict:
    src, desc = _source(args.material)
    resolutions = [int(r) for r in args.resolutions.split(",")]
    solvers = [s.strip() for s in args.solvers.split(",")]
    ss, t_eval, n_up = _grid_samples(src, args.fraction)
    vwi, vwo = sample_pairs(args.validation, "uniform", np.random.default_rng(12345))
    bench = _Bench(src, args.lam, args.weights, args.repeat, vwi, vwo, src.eval(vwi, vwo))
    n = len(ss)
    print(f"source: {desc}")
    print(f"samples: {n} MERL-grid pairs ({n_up} above the horizon, "
          f"{int(np.count_nonzero(~ss.valid))} invalid values masked); evaluation {t_eval:.2f} s (excluded)")
    _warm_up(bench, ss, resolutions, solvers)
    rows = _solver_runs(bench, ss, resolutions, solvers, args.qmr_tol)
    scaling = [] if args.no_scaling or "fast" not in solvers else _scaling_runs(bench, ss, resolutions, rows)
    _print_table(rows)
    ratios = _ratios(rows, resolutions)
    fits = _scaling_fits(scaling, resolutions)
    return {"source": desc, "samples": n, "sample_eval_s": t_eval, "lam": args.lam, "weights": args.weights,
            "runs": rows,
            "ratios": ratios, "scaling": scaling, "scaling_fit": fits,
            "targets": {"fast_32_s": 1.0, "fast_64_s": 5.0, "peak_bytes": 2 ** 30, "speedup": 10.0}}


def _grid_samples(src, fraction: float):
    """The MERL-grid pairs (a seeded *fraction* of them), *src* evaluated on them and
    weighted by their cell measure. -> ``(SampleSet, evaluation seconds, pairs above the horizon)``."""
    t0 = time.perf_counter()
    wi, wo, *_ = merl_grid()
    if fraction < 1:
        keep = np.sort(np.random.default_rng(0).choice(len(wi), int(len(wi) * fraction), replace=False))
        wi, wo = wi[keep], wo[keep]
    f = np.zeros((len(wi), 3))
    up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    step = 1 << 17
    for s in range(0, len(wi), step):
        f[s:s + step] = src.eval(wi[s:s + step], wo[s:s + step], check=False)
    t_eval = time.perf_counter() - t0
    cw = cell_weights()
    cw = cw if fraction >= 1 else cw[keep]
    return SampleSet(wi, wo, f, weight=cw), t_eval, int(up.sum())


def _fit(bench: _Bench, res, solver, sset, **kw):
    """One pqp/parabolic fit of *sset* (no validation, no progress bar)."""
    return fit(bench.src, samples=sset, resolution=res, solver=solver, lam=bench.lam, validation=0,
               progress=False, **kw)


def _warm_up(bench: _Bench, ss, resolutions, solvers):
    """Imports, BLAS/LAPACK initialisation, first-touch of code paths: one small fit of each kind."""
    for res in resolutions:
        for solver in solvers:
            _fit(bench, res, solver, SampleSet(ss.wi[:2000], ss.wo[:2000], ss.f[:2000]))


def _timed_fit(bench: _Bench, res, solver, sset, tol, memory=True) -> dict:
    """Wall time, peak memory and validation error of one fit (``fast``: best of ``repeat``)."""
    def run_fit():
        return _fit(bench, res, solver, sset, tol=tol, weights=bench.weights)

    if solver == "fast":
        # timed without tracemalloc (its per-allocation hook would be timed too),
        # then once more under tracemalloc for the peak
        walls = []
        for _ in range(max(1, bench.repeat)):
            fac, w_, _, drss = _measure(run_fit, trace=False)
            walls.append(w_)
        wall = min(walls)
        peak = _measure(run_fit, trace=True)[2] if memory else 0
    else:  # one run (a few large allocations per iteration: small overhead)
        fac, wall, peak, drss = _measure(run_fit, trace=memory)
        walls = [wall]
    ev = evaluate(fac, bench.vwi, bench.vwo, bench.vf)
    m = fac.meta
    return {"resolution": res, "solver": solver, "samples": len(sset), "wall_s": wall,
            "wall_s_all": walls,
            "solve_s": m["times"]["solve_s"], "peak_traced_bytes": int(peak), "maxrss_growth_bytes": int(drss),
            "validation_rel_rms": ev["float"]["rel_rms"], "validation_rel_rms_8bit": ev["8bit"]["rel_rms"],
            "validation_log_rmse": ev["float"]["log_rmse"], "iterations": m["solve"]["iterations"],
            "residual": m["solve"]["residual"], "converged": m["solve"]["converged"], "tol": tol,
            "solver_info": {k: v for k, v in m["solve"]["info"].items()
                            if k in ("factor_dtype", "factor_s", "accumulate_s", "fallback")}}


def _solver_runs(bench: _Bench, ss, resolutions, solvers, qmr_tol) -> list:
    """Every (resolution, solver) fit of all samples, each printed as it finishes."""
    rows = []
    for res in resolutions:
        for solver in solvers:
            tol = qmr_tol if solver == "qmr" else 1e-10
            r = _timed_fit(bench, res, solver, ss, tol)
            rows.append(r)
            print(f"  {solver:5s} {res:3d}²: {r['wall_s']:8.2f} s  peak {r['peak_traced_bytes'] / 2**20:7.0f} MiB "
                  f"(maxrss +{r['maxrss_growth_bytes'] / 2**20:.0f} MiB)  val rel RMS {r['validation_rel_rms']:.5f} "
                  f"(8-bit {r['validation_rel_rms_8bit']:.5f})  its {r['iterations']}", flush=True)
    return rows


def _scaling_runs(bench: _Bench, ss, resolutions, rows) -> list:
    """``fast`` on ¼, ½ and all of the samples (all: the run already in *rows*)."""
    n = len(ss)
    rng = np.random.default_rng(1)
    scaling = []
    for res in resolutions:
        for frac in (0.25, 0.5, 1.0):
            if frac < 1:
                keep = np.sort(rng.choice(n, int(n * frac), replace=False))
                sub = SampleSet(ss.wi[keep], ss.wo[keep], ss.f[keep],
                                weight=None if ss.weight is None else ss.weight[keep])
                r = _timed_fit(bench, res, "fast", sub, 1e-10, memory=False)
            else:
                r = next(x for x in rows if x["resolution"] == res and x["solver"] == "fast")
            scaling.append({"resolution": res, "samples": r["samples"], "wall_s": r["wall_s"],
                            "us_per_sample": 1e6 * r["wall_s"] / r["samples"]})
    return scaling


def _print_table(rows):
    """The runs side by side: time, peak memory, validation error."""
    print()
    print(f"{'res':>4s} {'solver':>6s} {'time s':>9s} {'peak MiB':>9s} {'val relRMS':>11s} {'8-bit':>9s}")
    for r in rows:
        print(f"{r['resolution']:4d} {r['solver']:>6s} {r['wall_s']:9.2f} {r['peak_traced_bytes'] / 2**20:9.0f} "
              f"{r['validation_rel_rms']:11.5f} {r['validation_rel_rms_8bit']:9.5f}")


def _ratios(rows, resolutions) -> list:
    """qmr / fast ratios of time, peak memory and error per resolution (printed)."""
    ratios = []
    for res in resolutions:
        a = next((x for x in rows if x["resolution"] == res and x["solver"] == "fast"), None)
        b = next((x for x in rows if x["resolution"] == res and x["solver"] == "qmr"), None)
        if a and b:
            ratios.append({"resolution": res, "time_qmr_over_fast": b["wall_s"] / a["wall_s"],
                           "peak_qmr_over_fast": b["peak_traced_bytes"] / max(a["peak_traced_bytes"], 1),
                           "error_qmr_over_fast": b["validation_rel_rms"] / a["validation_rel_rms"]})
            q = ratios[-1]
            print(f"{res:4d}   qmr/fast: time ×{q['time_qmr_over_fast']:.1f}, peak memory ×{q['peak_qmr_over_fast']:.2f}, "
                  f"validation error ×{q['error_qmr_over_fast']:.4f}")
    return ratios


def _scaling_fits(scaling, resolutions) -> list:
    """Least-squares line time ≈ fixed + slope × samples per resolution (printed)."""
    fits = []
    if not scaling:
        return fits
    print("fast, time vs samples: " + "; ".join(
        f"{s['resolution']}² {s['samples']}: {s['wall_s']:.2f} s ({s['us_per_sample']:.2f} µs/sample)"
        for s in scaling))
    for res in resolutions:
        pts = [(s["samples"], s["wall_s"]) for s in scaling if s["resolution"] == res]
        if len(pts) >= 2:
            x, y = np.array(pts, dtype=float).T
            slope, icpt = np.polyfit(x, y, 1)
            pred = slope * x + icpt
            fits.append({"resolution": res, "fixed_s": float(icpt), "us_per_sample": float(slope * 1e6),
                         "max_rel_deviation": float(np.max(np.abs(pred - y) / y))})
            print(f"  {res}²: time ≈ {icpt:.2f} s + {slope * 1e6:.3f} µs × samples "
                  f"(max deviation from the line {fits[-1]['max_rel_deviation']:.0%})")
    return fits
