"""``brdfactor bench sources``: time to evaluate the 1,458,000 MERL-grid pairs per source kind.

The pairs are :func:`brdfactor.directions.merl_grid` (90 θh × 90 θd × 180 φd cell
centres) — the dense workload of tabulating or resampling a BRDF. Each source kind
is timed through the public ``eval`` (direction validation included), best of
``--repeat`` runs, against an analytic model as the baseline:

=================  ===========================================================  ========
source             what                                                         target
=================  ===========================================================  ========
analytic           an analytic model (``--model``, default GGX), the baseline   —
MERL nearest       MERL ``.binary`` table, reference floor-of-bin lookup        < 1 s
MERL trilinear     same table, trilinear between cell centres                   < 1 s
Neural-BRDF        Sztrajman et al. 2021 network (``--nbrdf``)                  < 1 s
RGL                RGL/EPFL ``.bsdf``, vndf inversion + bilinear (``--rgl``)    < 5 s
=================  ===========================================================  ========

The MERL table is written to a temporary file from the analytic model and opened
through :func:`brdfactor.open_source`, so the MERL reader's whole path is exercised.
A source whose reader or data is absent is skipped with a note.
"""
from __future__ import annotations

import importlib
import tempfile
import time
from pathlib import Path

import brdfactor

from ..directions import merl_grid
from ..formats.merl2003 import write_merl
from ..testing import shared_root

NAME = "sources"
HELP = "evaluation time of the 1,458,000 MERL-grid pairs for each source kind"

TARGETS = {"MERL nearest": 1.0, "MERL trilinear": 1.0, "Neural-BRDF": 1.0, "RGL": 5.0}


def add_arguments(p):
    root = shared_root()
    p.add_argument("--model", default="ggx", help="analytic baseline model spec (default: ggx)")
    p.add_argument("--rgl", default=str(root / "rgl" / "aurora_white_rgb.bsdf"),
                   help="RGL .bsdf file (default: the shared aurora_white)")
    p.add_argument("--nbrdf", default=str(root / "merl-nbrdf" / "gold-paint.h5"),
                   help="Neural-BRDF .h5 file (default: the shared gold-paint)")
    p.add_argument("--repeat", type=int, default=1, help="timed runs per source, best kept")


def _time(src, wi, wo, repeat):
    best = float("inf")
    for _ in range(max(1, repeat)):
        t = time.perf_counter()
        src.eval(wi, wo)
        best = min(best, time.perf_counter() - t)
    return best


def _sources(args, tmpdir):
    """Yield (label, source or None, note)."""
    try:
        base = brdfactor.open_source(args.model)
    except brdfactor.BRDFactorError as exc:
        base = brdfactor.open_source("lambert")
        yield "analytic", base, f"--model {args.model!r} unusable ({exc}); lambert used"
    else:
        yield "analytic", base, base.name
    path = write_merl(base, Path(tmpdir) / "bench.binary")
    merl = brdfactor.open_source(path)
    yield "MERL nearest", merl.with_interpolation("nearest"), f"{base.name} tabulated"
    yield "MERL trilinear", merl.with_interpolation("trilinear"), f"{base.name} tabulated"
    for label, path, module in (("Neural-BRDF", args.nbrdf, "nbrdf2021"), ("RGL", args.rgl, "rgl2018")):
        if not Path(path).exists():
            yield label, None, f"{path} absent"
            continue
        try:
            importlib.import_module(f"brdfactor.formats.{module}")
        except ImportError:
            yield label, None, f"reader formats/{module}.py not available"
            continue
        try:
            src = brdfactor.open_source(path)
        except brdfactor.BRDFactorError as exc:
            yield label, None, str(exc)
            continue
        yield label, src, Path(path).name


def run(args) -> dict:
    wi, wo = merl_grid()[:2]
    n = wi.shape[0]
    rows = []
    with tempfile.TemporaryDirectory(prefix="brdfactor-bench-") as tmp:
        for label, src, note in _sources(args, tmp):
            if src is None:
                rows.append({"source": label, "seconds": None, "target": TARGETS.get(label),
                             "pass": None, "note": "skipped: " + note})
                continue
            src.eval(wi[:1000], wo[:1000])  # warm-up (lazy tables, imports)
            sec = _time(src, wi, wo, args.repeat)
            target = TARGETS.get(label)
            rows.append({"source": label, "seconds": sec, "target": target,
                         "pass": None if target is None else bool(sec < target), "note": note})
    base = rows[0]["seconds"]
    print(f"evaluating {n:,} MERL-grid pairs (best of {max(1, args.repeat)})")
    print(f"{'source':<16} {'seconds':>9} {'target':>8} {'pass':>6} {'vs analytic':>12}  note")
    for r in rows:
        sec = "-" if r["seconds"] is None else f"{r['seconds']:.3f}"
        tgt = "-" if r["target"] is None else f"< {r['target']:g}"
        ok = "-" if r["pass"] is None else ("yes" if r["pass"] else "NO")
        ratio = "-" if r["seconds"] is None or not base else f"{r['seconds'] / base:.2f}x"
        print(f"{r['source']:<16} {sec:>9} {tgt:>8} {ok:>6} {ratio:>12}  {r['note']}")
    return {"pairs": n, "repeat": max(1, args.repeat), "results": rows,
            "all_pass": all(r["pass"] is not False for r in rows)}
