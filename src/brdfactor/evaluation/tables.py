r"""Summary tables of batch results (markdown): per dataset and method, median and quartiles.

A record is one (material, method) result (:mod:`.batch`). For every dataset and
method :func:`summary_markdown` gives, per metric, ``median [q1, q3]`` over the
materials with a finite value; then the **margins of** ``best``: for every other
method and dataset the median over materials of the paired difference
(other − best for lower-is-better metrics, best − other for PSNR, so a positive margin
means ``best`` is better), the fraction of materials where ``best`` wins, and the
materials where ``best`` loses on the primary metrics.
"""
from __future__ import annotations

import math

import numpy as np

#: metrics of the tables: key -> (label, higher is better, format)
METRICS = {
    "rel_rms": ("rel RMS", False, "{:.3f}"),
    "rel_rms_trim": ("rel RMS trimmed", False, "{:.3f}"),
    "rel_rms_float": ("rel RMS (float)", False, "{:.3f}"),
    "log_rmse": ("log RMSE", False, "{:.3f}"),
    "cos_rmse": ("cos RMSE", False, "{:.4f}"),
    "max_rel": ("max rel", False, "{:.2f}"),
    "psnr_sphere": ("PSNR sphere", True, "{:.2f}"),
    "flip_sphere": ("FLIP sphere", False, "{:.4f}"),
    "psnr_sphere_heldout": ("PSNR sphere held out", True, "{:.2f}"),
    "flip_sphere_heldout": ("FLIP sphere held out", False, "{:.4f}"),
    "psnr_venus": ("PSNR Venus", True, "{:.2f}"),
    "flip_venus": ("FLIP Venus", False, "{:.4f}"),
    "storage_bytes": ("bytes", False, "{:.0f}"),
    "fit_time_s": ("fit s", False, "{:.2f}"),
}
#: what the summary says of the trimmed relative RMS (when the records have it)
TRIM_NOTE = ("\"rel RMS trimmed\": the relative RMS without the worst 0.1 % of the validation pairs "
             "(by each pair's own relative RMS; brdfactor.factor.metrics.TRIM_FRACTION). ")
#: what the summary says of the held-out sphere image (when the records have it)
HELDOUT_NOTE = ("\"held out\" images (scattered data): each method's K-fold held-out predictions at the "
                "measured pairs, interpolated with the reference interpolant's own weights "
                "(brdfactor.evaluation.evaluate.held_out_image_metrics); the plain sphere image's reference "
                "is that interpolant of all measurements, which the separable baselines are fitted to. ")
#: metrics on which "best loses" is reported
PRIMARY = ("rel_rms", "rel_rms_trim", "log_rmse", "psnr_sphere", "psnr_sphere_heldout")


def _num(v):
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def quartiles(values) -> tuple:
    """``(median, q1, q3, n)`` of the finite values (NaNs when none)."""
    a = np.array([x for x in (_num(v) for v in values) if x is not None])
    if a.size == 0:
        return (float("nan"),) * 3 + (0,)
    q1, med, q3 = np.percentile(a, [25, 50, 75])
    return float(med), float(q1), float(q3), int(a.size)


def _fmt(fmt, x):
    return "–" if x is None or not math.isfinite(x) else fmt.format(x)


def _present(records, metrics):
    return [m for m in metrics if any(_num(r.get(m)) is not None for r in records)]


def group(records) -> dict:
    """``{dataset: {method: [records]}}`` of the successful records."""
    out: dict = {}
    for r in records:
        if r.get("status", "ok") != "ok":
            continue
        out.setdefault(str(r.get("dataset", "?")), {}).setdefault(str(r.get("method", "?")), []).append(r)
    return out


def summary_table(records, metrics=None, methods=None) -> str:
    """The per-dataset, per-method ``median [q1, q3]`` table (markdown)."""
    metrics = _present(records, metrics or METRICS)
    lines = []
    for ds, by in sorted(group(records).items()):
        order = [m for m in (methods or by) if m in by] + [m for m in by if methods and m not in methods]
        lines += [f"### {ds}", "", "| method | n | " + " | ".join(METRICS[m][0] for m in metrics) + " |",
                  "|---|---:|" + "---:|" * len(metrics)]
        for meth in order:
            rs = by[meth]
            cells = []
            for m in metrics:
                med, q1, q3, n = quartiles(r.get(m) for r in rs)
                f = METRICS[m][2]
                cells.append(_fmt(f, med) + (f" [{_fmt(f, q1)}, {_fmt(f, q3)}]" if n > 1 else ""))
            lines.append(f"| {meth} | {len(rs)} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def margins(records, best: str = "best", metrics=None) -> list:
    """Paired margins of *best* over every other method, per dataset.

    Returns a list of dicts ``{dataset, method, metric, median_margin, q1, q3, wins, n,
    losses: [material, ...]}`` (positive margin: *best* is better).
    """
    metrics = _present(records, metrics or PRIMARY)
    out = []
    for ds, by in sorted(group(records).items()):
        if best not in by:
            continue
        ref = {r["material"]: r for r in by[best]}
        for meth, rs in by.items():
            if meth == best:
                continue
            for m in metrics:
                hib = METRICS.get(m, ("", False))[1]
                d, losers = [], []
                for r in rs:
                    a, b = _num(ref.get(r["material"], {}).get(m)), _num(r.get(m))
                    if a is None or b is None:
                        continue
                    diff = (a - b) if hib else (b - a)
                    d.append(diff)
                    if diff < 0:
                        losers.append(r["material"])
                if not d:
                    continue
                med, q1, q3, n = quartiles(d)
                out.append({"dataset": ds, "method": meth, "metric": m, "median_margin": med, "q1": q1,
                            "q3": q3, "wins": int(sum(x > 0 for x in d)), "n": n, "losses": sorted(losers)})
    return out


def margins_markdown(records, best: str = "best", metrics=None) -> str:
    rows = margins(records, best, metrics)
    if not rows:
        return f"(no paired results of `{best}` and another method)\n"
    lines = [f"Margins of `{best}` (positive: `{best}` better; PSNR in dB, others in their units): "
             "median [q1, q3] of the paired difference over materials, and wins / n.", "",
             "| dataset | vs method | metric | median margin | wins / n | materials where best loses |",
             "|---|---|---|---:|---:|---|"]
    for r in rows:
        f = METRICS.get(r["metric"], ("", False, "{:.4g}"))[2]
        loses = ", ".join(r["losses"][:12]) + (f" (+{len(r['losses']) - 12} more)" if len(r["losses"]) > 12 else "")
        lines.append(f"| {r['dataset']} | {r['method']} | {METRICS.get(r['metric'], (r['metric'],))[0]} | "
                     f"{_fmt(f, r['median_margin'])} [{_fmt(f, r['q1'])}, {_fmt(f, r['q3'])}] | "
                     f"{r['wins']} / {r['n']} | {loses or '—'} |")
    return "\n".join(lines) + "\n"


def summary_markdown(records, methods=None, best: str = "best") -> str:
    """The whole ``summary.md``: the table, the margins of *best*, the failures."""
    ok = [r for r in records if r.get("status", "ok") == "ok"]
    bad = [r for r in records if r.get("status", "ok") != "ok"]
    mats = sorted({r.get("material") for r in records})
    lines = ["# brdfactor batch summary", "",
             f"{len(mats)} materials, {len(ok)} finished tasks, {len(bad)} failed. "
             "BRDF metrics with each model's 8-bit storage (log8 for log-interpolated homomorphic "
             "models, unorm8 for the paper's linear one, sRGB / snorm8 for separable ones; "
             "\"float\": unquantised) on the validation set "
             "(fresh random pairs; held-out folds for scattered data); image metrics over covered "
             "pixels, same storage. " + (TRIM_NOTE if _present(ok, ("rel_rms_trim",)) else "") +
             (HELDOUT_NOTE if _present(ok, ("psnr_sphere_heldout",)) else "") +
             "Cells: median [q1, q3] over materials.", "", summary_table(ok, methods=methods)]
    if any(r.get("method") == best for r in ok):
        lines += ["## Margins of best", "", margins_markdown(ok, best)]
    if bad:
        lines += ["## Failed tasks", "", "| material | method | error |", "|---|---|---|"]
        for r in bad:
            msg = str(r.get("error", "")).replace("|", "\\|").replace("\n", " ")[:300]
            lines.append(f"| {r.get('material')} | {r.get('method')} | {r.get('error_type', '')}: {msg} |")
        lines.append("")
    return "\n".join(lines)
