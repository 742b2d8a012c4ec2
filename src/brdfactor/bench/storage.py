r"""``brdfactor bench storage``: error against storage, the picture a user decides from.

For each source and each budget *B* (bytes, default 256 B … 24 KB), every method is fitted
at the largest size its 8-bit storage allows within *B* and scored on the same fresh
random pairs (log RMSE and relative RMS of the stored model):

``best``      :func:`brdfactor.factor.auto.auto_fit` at budget *B* (``fit --auto --budget B``);
``nmf-hd``, ``svd-k-hd``  the 4-term NMF / signed SVD of Lawrence et al. 2004 / Kautz & McCool 1999
              in the half/difference frame, their texel budget ⌊(B − 24)/3⌋ per channel;
``ggx1``, ``ggx2``, ``npf``  analytic / 1-D-table fits at their own, fixed storage (one point each).

A scattered measured source (CURET: ~200 measurements; :func:`~brdfactor.base.source.is_scattered`)
has no truth between its measurements, so there every point is K-fold *held out*
(``--folds``, default 5, the folds of :func:`brdfactor.evaluation.evaluate.fold_rows`): each
fold's model is fitted to a :class:`~brdfactor.evaluation.evaluate.TrainingSource` of the other
folds and predicts the fold's measurements, and the errors pool every measurement once —
as ``brdfactor batch`` scores scattered data.

The figure is log-log error vs bytes per source, with the median over sources; the table
prints ``best`` next to the strongest baseline at each budget, as a ratio.
"""
from __future__ import annotations

import time

import numpy as np

from .._io import atomic_path
from .._optional import require
from ..base.source import is_scattered
from ..baselines import get_baseline
from ..baselines.bagher2016 import fit_bagher2016
from ..baselines.ngan2005 import fit_ngan2005
from ..baselines.separable import equal_storage_resolution
from ..directions.sampling import sample_pairs
from ..errors import FitError, InputError
from ..evaluation.evaluate import training_folds
from ..factor.auto import auto_fit, candidates, scattered_resolution
from ..factor.config import FitConfig
from ..factor.metrics import errors as error_metrics
from ..registry import open_source

NAME = "storage"
HELP = "error vs storage (256 B .. 24 KB): best (fit --auto) against NMF, SVD, GGX and NPF"
EXAMPLES = """\
examples:
  brdfactor bench storage ggx:alpha=0.2 satin -o bench-storage.json --figure storage.png
  brdfactor bench storage ../shared/data/merl-nbrdf/gold-paint.h5 --budgets 512,2048,6204
"""
#: the default budgets (bytes)
BUDGETS = (256, 512, 1024, 2048, 4096, 6204, 12288, 24576)
#: separable methods swept over the budget: name -> (baseline, terms, parameterisation)
SEPARABLE = {"nmf-hd": ("lawrence2004-nmf", 4, "halfdiff"), "svd-k-hd": ("kautz1999-svd", 4, "halfdiff")}
#: methods of fixed storage
FIXED = ("ggx1", "ggx2", "npf")


def add_arguments(p):
    p.add_argument("sources", nargs="*", default=["ggx:alpha=0.2", "satin"], metavar="SOURCE",
                   help="BRDF specs (default: ggx:alpha=0.2 satin)")
    p.add_argument("--budgets", default=",".join(map(str, BUDGETS)), help="bytes, comma separated")
    p.add_argument("--methods", default="best,nmf-hd,svd-k-hd,ggx1,ggx2,npf", help="comma separated")
    p.add_argument("--samples", type=int, default=50_000, help="fit samples of best (default 50000)")
    p.add_argument("--validation", type=int, default=50_000, help="fresh pairs of the errors")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--folds", type=int, default=5, help="held-out folds of a scattered source (default 5)")
    p.add_argument("--figure", default=None, metavar="PNG", help="write the log-log figure here")


def _predict(model, wi, wo):
    """*model* as stored (its 8-bit storage) at ``(N, 3)`` pairs."""
    kw = {"quantize": model.storage_8bit} if hasattr(model, "storage_8bit") else {}
    return model.eval(wi, wo, check=False, **kw)


def _score(pred, f, valid, wi, wo) -> dict:
    e = error_metrics(pred, f, valid, wi, wo)
    return {"log_rmse": e["log_rmse"], "rel_rms": e["rel_rms"], "rel_rms_trim": e["rel_rms_trim"]}


def _held_out(method, src, budget, args):
    """``(model of the last fold, pooled held-out predictions (N, 3))`` of *method* on the
    measurements of a scattered *src*, or ``(None, None)`` where it does not fit / apply."""
    ss = src.samples()
    pred = np.empty_like(ss.f)
    model = None
    for test, training in training_folds(src, ss, int(args.folds), int(args.seed)):
        model = _fit_method(method, training, budget, args)
        if model is None:
            return None, None
        pred[test] = _predict(model, ss.wi[test], ss.wo[test])
    return model, pred


def _fit_method(method, src, budget, args):
    """A model of *method* within *budget* bytes, or None when it does not fit / apply."""
    if method == "best":
        try:
            if is_scattered(src):
                scattered_resolution(budget)
            else:
                candidates(bool(src.isotropic), budget)
        except InputError:
            return None
        return auto_fit(src, FitConfig(seed=args.seed, validation=0, samples=args.samples), budget=budget,
                        progress=False)
    if method in SEPARABLE:
        base, terms, param = SEPARABLE[method]
        texels = (budget - 24) // 3
        if texels < 2 * terms * 4:
            return None

        b = get_baseline(base)
        kw = {"seed": args.seed} if b.seeded else {}
        r = equal_storage_resolution(texels, b.n_textures(terms))
        while r >= 2:  # the texels at the largest side whose whole storage fits
            model = b.fit(src, terms=terms, param=param, resolution=r, **kw)
            if model.storage_bytes(8) <= budget:
                return model
            r -= 1
        return None
    if method == "npf":
        return fit_bagher2016(src, seed=args.seed) if src.isotropic else None
    return fit_ngan2005(src, lobes=int(method[-1]), seed=args.seed)


def sweep(src, budgets, methods, args, wi, wo) -> list:
    """Records ``{source, method, budget, storage_bytes, log_rmse, rel_rms, rel_rms_trim, fit_s,
    scored}`` (``scored``: "fresh pairs" or "K-fold held-out measurements"; ``fit_s`` per fit)."""
    held = is_scattered(src)
    if held:
        ss = src.samples()
        wi, wo, f, valid = ss.wi, ss.wo, ss.f, ss.valid
        scored = f"{int(args.folds)}-fold held-out measurements"
    else:
        f, valid, scored = src.eval(wi, wo), None, "fresh pairs"
    out = []
    for method in methods:
        for budget in (budgets if method not in FIXED else [None]):
            t0 = time.perf_counter()
            try:
                if held:
                    model, pred = _held_out(method, src, budget, args)
                else:
                    model = _fit_method(method, src, budget, args)
                    pred = None if model is None else _predict(model, wi, wo)
            except FitError as exc:  # a method that cannot fit this size (too few texels): no point
                print(f"  {src.name:28s} {method:9s} at {budget} B: not fitted ({exc})")
                continue
            if model is None:
                continue
            fits = int(args.folds) if held else 1
            rec = {"source": src.name, "method": method, "budget": budget,
                   "storage_bytes": int(model.storage_bytes(8)), "fit_s": (time.perf_counter() - t0) / fits,
                   "scored": scored}
            rec.update(_score(pred, f, valid, wi, wo))
            if method == "best":
                rec["selected"] = model.meta["auto"]["selected"]
            out.append(rec)
            print(f"  {src.name:28s} {method:9s} {rec['storage_bytes']:6d} B  log RMSE {rec['log_rmse']:.4f}  "
                  f"rel RMS {rec['rel_rms']:.4f}  ({rec['fit_s']:.1f} s)", flush=True)
    return out


def ratio_table(records, budgets) -> list:
    """Per budget: the median log RMSE of best and of the best other method at ≤ that storage."""
    rows = []
    for b in budgets:
        per_src = {}
        for r in records:
            if r["storage_bytes"] <= b:
                key = "best" if r["method"] == "best" else "other"
                d = per_src.setdefault(r["source"], {})
                if r["method"] == "best" and r["budget"] != b:
                    continue
                d[key] = min(d.get(key, np.inf), r["log_rmse"])
        pairs = [(d["best"], d["other"]) for d in per_src.values() if "best" in d and "other" in d]
        if pairs:
            bst, oth = np.median([p[0] for p in pairs]), np.median([p[1] for p in pairs])
            rows.append({"budget": b, "best": float(bst), "best_other": float(oth), "ratio": float(bst / oth),
                         "n": len(pairs)})
    return rows


def plot(records, path) -> None:
    """Log-log error vs bytes: one panel per source (lines: swept methods; markers: fixed ones)."""
    matplotlib = require("matplotlib", "the storage figure")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sources = list(dict.fromkeys(r["source"] for r in records))
    # one colour per method in every panel, and one legend of them all (a method may be
    # missing from a panel: npf fits isotropic sources only)
    methods = list(dict.fromkeys(r["method"] for r in records))
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colour = {m: cycle[i % len(cycle)] for i, m in enumerate(methods)}
    handles = {}
    fig, axes = plt.subplots(1, len(sources), figsize=(4.2 * len(sources), 3.6), squeeze=False)
    for ax, s in zip(axes[0], sources):
        rs = [r for r in records if r["source"] == s]
        for m in dict.fromkeys(r["method"] for r in rs):
            pts = sorted((r["storage_bytes"], r["log_rmse"]) for r in rs if r["method"] == m)
            x, y = zip(*pts)
            style = dict(marker="o", lw=2.2) if m == "best" else (dict(marker="s", lw=1) if m not in FIXED
                                                                else dict(marker="*", ms=10, ls="none"))
            handles[m] = ax.plot(x, y, label=m, color=colour[m], **style)[0]
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("bytes (8-bit storage)")
        ax.set_title(s, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("log RMSE (fresh pairs; scattered: held out)")
    axes[0][-1].legend([handles[m] for m in methods if m in handles], [m for m in methods if m in handles],
                       fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def run(args) -> dict:
    try:
        budgets = sorted({int(b) for b in str(args.budgets).split(",") if b.strip()})
    except ValueError:
        raise InputError(f"--budgets must be integers, got {args.budgets!r}") from None
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    bad = [m for m in methods if m not in ("best", *SEPARABLE, *FIXED)]
    if int(args.folds) < 2:
        raise InputError(f"--folds must be at least 2, got {args.folds}")
    if bad or not budgets or min(budgets) <= 0:
        raise InputError(f"unknown methods {bad} (valid: best, {', '.join(SEPARABLE)}, {', '.join(FIXED)})"
                         if bad else "--budgets must be positive integers")
    wi, wo = sample_pairs(int(args.validation), "uniform", np.random.default_rng([int(args.seed), 31]))
    records = []
    for spec in args.sources:
        records += sweep(open_source(spec), budgets, methods, args, wi, wo)
    table = ratio_table(records, budgets)
    print("\nmedian log RMSE over sources, best vs the best other method at <= the same storage:")
    for r in table:
        print(f"  {r['budget']:6d} B: best {r['best']:.4f}  other {r['best_other']:.4f}  ratio {r['ratio']:.2f}")
    if args.figure:
        plot(records, args.figure)
        print(f"wrote {args.figure}")
    return {"budgets": budgets, "methods": methods, "validation_pairs": int(args.validation),
            "records": records, "summary": table}
