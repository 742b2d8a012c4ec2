"""``brdfactor batch INPUTS... -o OUTDIR``: every method on every material, in parallel (Dask).

Every option and input is checked (each file opened and validated, the scheduler
connected) before the first task starts; a bad one is a one-line error (exit status 2)
and nothing is created.
"""
from __future__ import annotations

import argparse

from ..errors import InputError
from ..evaluation.batch import (FOLDS, IMAGE_SIDE, MAX_PAIRS, VALIDATION_PAIRS, check_int, max_workers,
                                run_batch)
from ..evaluation.methods import METHODS, TEXEL_BUDGET
from ._options import parse_size

EXAMPLES = """\
examples:
  brdfactor batch ../shared/data/curet/abrdf.dat -o batch/ --workers 2
  brdfactor batch ../shared/data/rgl/ satin ggx:alpha=0.2 -o batch/ --methods paper,best,svd1 --size 128x128
  brdfactor batch ../shared/data/curet/abrdf.dat#leather -o batch/ --workers 0 --images none --no-progress

A re-run with the same OUTDIR skips the finished tasks (and retries failed ones).
"""


def parse_image_size(text, option: str = "--size") -> tuple:
    """``"WxH"`` (or a side ``"N"``, for N×N) -> ``(width, height)`` within the image range."""
    t = str(text).strip()
    if t.isdigit():
        side = check_int(t, option, *IMAGE_SIDE, "image side in pixels; or WIDTHxHEIGHT")
        return side, side
    return parse_size(t, option, minimum=IMAGE_SIDE[0], maximum=IMAGE_SIDE[1])


def register(sub):
    p = sub.add_parser(
        "batch", help="evaluate methods at equal storage over whole databases (parallel, resumable)",
        description=f"Fit and evaluate every method on every material of INPUTS, all at {TEXEL_BUDGET} "
                    "texels per channel, in parallel on Dask. Each finished task writes "
                    "OUTDIR/results/<material>/<method>.json (+ the model); a re-run skips finished tasks. "
                    "At the end: OUTDIR/results.json, results.csv, summary.md. Materials are named by "
                    "file and member (abrdf.dat#5 and abrdf.dat#leather are one material, curet-05-leather). "
                    "Everything is checked before the first task: a bad input or option creates nothing.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    # options are parsed in run(): a bad value is one clean line (exit 2), not a usage dump
    p.add_argument("inputs", nargs="*", metavar="INPUT",
                   help="files, folders (MERL/RGL/Neural-BRDF/CURET files inside), a CURET abrdf.dat "
                        "(all 61 samples), PATH#MEMBER, or source specs")
    p.add_argument("-o", "--out", "--output", dest="out", default=None, metavar="OUTDIR",
                   help="output folder: new, empty, or an earlier batch's (resumed) (required)")
    p.add_argument("--methods", default="paper,best",
                   help=f"comma-separated methods, or 'all' (default paper,best; choices: {', '.join(METHODS.choices)})")
    p.add_argument("--workers", default="2", metavar="N",
                   help=f"LocalCluster worker processes, 1 thread each, 0..{max_workers()} "
                        "(default 2; 0: run in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of an existing Dask scheduler (tcp://host:8786) instead of a LocalCluster")
    p.add_argument("--images", default="sphere",
                   help="image scenes: sphere, venus (GPU G-buffer), comma-separated, or 'none' (default sphere)")
    p.add_argument("--size", "--image-size", dest="size", default="256x256", metavar="WxH",
                   help=f"image size, WIDTHxHEIGHT (or a side), each {IMAGE_SIDE[0]}..{IMAGE_SIDE[1]} "
                        "(default 256x256)")
    p.add_argument("--validation", default=str(VALIDATION_PAIRS), metavar="N",
                   help="fresh random direction pairs on which each stored (8-bit) model is compared with "
                        f"an analytic or dense source, 1..{MAX_PAIRS:,} (default {VALIDATION_PAIRS}; "
                        "scattered data are compared on held-out measurements, see --folds)")
    p.add_argument("--folds", default="5", metavar="K",
                   help=f"folds of the cross-validated evaluation of scattered data, {FOLDS[0]}..{FOLDS[1]} "
                        "(default 5)")
    p.add_argument("--samples", default="default", metavar="N",
                   help=f"fit pairs of the homomorphic methods for non-scattered sources, 1..{MAX_PAIRS:,}, "
                        "or 'default': the fit's own, 200000 pairs for analytic sources (default)")
    p.add_argument("--seed", default="0", metavar="N", help="random seed, >= 0 (default 0)")
    p.add_argument("--no-progress", "--quiet", dest="no_progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def parse_samples(text, option: str = "--samples"):
    """``"default"`` -> None, else a count of fit pairs within 1..MAX_PAIRS."""
    if str(text).strip().lower() == "default":
        return None
    return check_int(text, option, 1, MAX_PAIRS, "fit pairs, or 'default'")


def run(args) -> int:
    if not args.inputs:
        raise InputError("no INPUT given (files, folders, CURET databases or source specs; see --help)")
    if args.out is None:
        raise InputError("-o/--out OUTDIR is required (the output folder)")
    images = () if args.images.strip() in ("", "none") else tuple(
        s.strip() for s in args.images.split(",") if s.strip())
    rep = run_batch(args.inputs, args.out, methods=args.methods,
                    workers=check_int(args.workers, "--workers", 0, max_workers()),
                    scheduler=args.scheduler, images=images, validation=args.validation,
                    image_size=parse_image_size(args.size), k=args.folds, seed=args.seed,
                    samples=parse_samples(args.samples), progress=not args.no_progress)
    return 1 if rep.failed else 0
