"""``brdfactor bench io``: ``brdfactor eval`` end to end on the 1,458,000 MERL-grid pairs.

Runs the ``eval`` command in-process (spec opened, ``--in`` ``.npz`` read and validated,
evaluated, ``-o`` ``.npz`` written atomically) on a Neural-BRDF network (``--nbrdf``,
default the shared gold-paint; the analytic ``--model`` when absent), once writing the
default uncompressed ``.npz`` (ours) and once with ``--compress`` (the 0.2 behaviour,
``numpy.savez_compressed``), best of ``--repeat``; and the writes alone. Issue 12's
target: ≤ 1.5 s end to end (5.0 s before, 3.5 s of it compressing random floats).

Then ``brdfactor fit`` of that output (the measured sample set of the grid, its empty
below-horizon rows dropped by the reader; pqp 32², validated on held-out
measurements) in-process: ours (the fit and its held-out refit share one pass over the
data, the refit solved by PCG on the fit's factor) against the two-pass path (a second
accumulation and Cholesky for the refit, the 0.2 behaviour: ``SPLIT_MAX = 0``); and
ours once more in a fresh process (imports and exit included). Issue 12's target: ≤ 1.5 s
end to end at 32².
"""
from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .._io import savez_atomic
from ..cli.main import main as cli_main
from ..directions import merl_grid
from ..factor import fit as fitmod
from ..testing import shared_root

NAME = "io"
HELP = "brdfactor eval end to end on the MERL grid: uncompressed .npz (ours) vs --compress"
TARGET = 1.5


def add_arguments(p):
    p.add_argument("--nbrdf", default=str(shared_root() / "merl-nbrdf" / "gold-paint.h5"),
                   help="Neural-BRDF .h5 file to evaluate (default: the shared gold-paint)")
    p.add_argument("--model", default="ggx", help="analytic model used when --nbrdf is absent")
    p.add_argument("--repeat", type=int, default=1, help="timed runs of each, best kept")


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(max(1, repeat)):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _eval_cmd(argv):
    with contextlib.redirect_stdout(io.StringIO()):
        rc = cli_main(argv)
    if rc != 0:
        raise RuntimeError(f"brdfactor {' '.join(argv)} failed with status {rc}")


def run(args) -> dict:
    source = args.nbrdf if Path(args.nbrdf).is_file() else args.model
    wi, wo = merl_grid()[:2]
    n, repeat = len(wi), max(1, args.repeat)
    with tempfile.TemporaryDirectory(prefix="brdfactor-bench-io-") as tmp:
        dirs, out = str(Path(tmp) / "dirs.npz"), str(Path(tmp) / "f.npz")
        savez_atomic(dirs, compress=False, wi=wi, wo=wo)
        f = np.random.default_rng(0).random((n, 3))
        rows = {}
        for label, extra, comp in (("ours (uncompressed)", [], False), ("--compress", ["--compress"], True)):
            end = _best(lambda extra=extra: _eval_cmd(["eval", source, "--in", dirs, "-o", out, *extra]), repeat)
            write = _best(lambda comp=comp: savez_atomic(out, compress=comp, f=f, wi=wi, wo=wo), repeat)
            rows[label] = {"end_to_end_s": end, "write_s": write, "bytes": Path(out).stat().st_size}
        _eval_cmd(["eval", source, "--in", dirs, "-o", out])
        fits = _time_fit(out, str(Path(tmp) / "fit.bfac"), repeat)
    ours, comp = rows["ours (uncompressed)"], rows["--compress"]
    print(f"brdfactor eval {source} on {n:,} MERL-grid pairs (best of {repeat})")
    print(f"{'':<22} {'end to end s':>13} {'write only s':>13} {'file MB':>9}")
    for label, r in rows.items():
        print(f"{label:<22} {r['end_to_end_s']:>13.3f} {r['write_s']:>13.3f} {r['bytes'] / 1e6:>9.1f}")
    print(f"ratio --compress / ours: end to end {comp['end_to_end_s'] / ours['end_to_end_s']:.2f}x, "
          f"write {comp['write_s'] / ours['write_s']:.2f}x; target <= {TARGET} s end to end: "
          f"{'yes' if ours['end_to_end_s'] <= TARGET else 'NO'}")
    _print_fit(fits)
    return {"source": source, "pairs": n, "repeat": repeat, "results": rows, "target_s": TARGET, "fit": fits,
            "ratio_end_to_end": comp["end_to_end_s"] / ours["end_to_end_s"],
            "ratio_write": comp["write_s"] / ours["write_s"],
            "pass": bool(ours["end_to_end_s"] <= TARGET)}


def _time_fit(samples: str, out: str, repeat: int) -> dict:
    """``brdfactor fit SAMPLES -o OUT``: in-process, one pass (ours) and two passes, best of
    *repeat* each; then ours in a fresh process."""
    argv = ["fit", samples, "-o", out, "--no-progress"]
    split_max = fitmod.SPLIT_MAX
    rows = {}
    try:
        for label, limit in (("ours (one pass)", split_max), ("two passes", 0)):
            fitmod.SPLIT_MAX = limit
            rows[label] = {"in_process_s": _best(lambda: _eval_cmd(argv), repeat)}
    finally:
        fitmod.SPLIT_MAX = split_max
    cmd = [sys.executable, "-m", "brdfactor.cli.main", *argv]
    rows["ours (one pass)"]["fresh_process_s"] = _best(lambda: subprocess.run(cmd, check=True, capture_output=True),
                                                       repeat)
    ours, two = rows["ours (one pass)"], rows["two passes"]
    return {"results": rows, "ratio_in_process": two["in_process_s"] / ours["in_process_s"],
            "target_s": TARGET, "pass": bool(ours["fresh_process_s"] <= TARGET)}


def _print_fit(fits: dict) -> None:
    r = fits["results"]
    print("\nbrdfactor fit of that output (pqp 32², validated on held-out measurements)")
    print(f"{'':<22} {'in process s':>13} {'fresh process s':>16}")
    for label, x in r.items():
        fresh = f"{x['fresh_process_s']:>16.3f}" if "fresh_process_s" in x else f"{'':>16}"
        print(f"{label:<22} {x['in_process_s']:>13.3f} {fresh}")
    print(f"ratio two passes / ours: {fits['ratio_in_process']:.2f}x in process; target <= {TARGET} s end to end: "
          f"{'yes' if fits['pass'] else 'NO'}")
