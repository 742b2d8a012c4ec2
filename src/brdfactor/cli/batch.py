"""``brdfactor batch INPUTS... -o OUTDIR``: every method on every material, in parallel (Dask)."""
from __future__ import annotations

from ..errors import InputError
from ..evaluation.batch import run_batch
from ..evaluation.methods import METHODS, TEXEL_BUDGET


def register(sub):
    p = sub.add_parser(
        "batch", help="evaluate methods at equal storage over whole databases (parallel, resumable)",
        description=f"Fit and evaluate every method on every material of INPUTS, all at {TEXEL_BUDGET} "
                    "texels per channel, in parallel on Dask. Each finished task writes "
                    "OUTDIR/results/<material>/<method>.json (+ the model); a re-run skips finished tasks. "
                    "At the end: OUTDIR/results.json, results.csv, summary.md.")
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="files, folders (MERL/RGL/Neural-BRDF/CURET files inside), a CURET abrdf.dat "
                        "(all 61 samples), or source specs")
    p.add_argument("-o", "--out", required=True, metavar="OUTDIR", help="output folder")
    p.add_argument("--methods", default="paper,best",
                   help=f"comma-separated methods, or 'all' (default paper,best; choices: {', '.join(METHODS.choices)})")
    p.add_argument("--workers", type=int, default=2,
                   help="LocalCluster worker processes, 1 thread each (default 2; 0: run in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of an existing Dask scheduler (tcp://host:8786) instead of a LocalCluster")
    p.add_argument("--images", default="sphere",
                   help="image scenes: sphere, venus (GPU G-buffer), comma-separated, or 'none' (default sphere)")
    p.add_argument("--image-size", type=int, default=256, metavar="PX", help="image side (default 256)")
    p.add_argument("--validation", type=int, default=100_000, metavar="N",
                   help="fresh random validation pairs for analytic/dense sources (default 100000)")
    p.add_argument("--folds", type=int, default=5, metavar="K",
                   help="folds of the cross-validated evaluation of scattered data (default 5)")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="fit samples of the homomorphic methods for non-scattered sources "
                        "(default: the fit's own, 200000 pairs for analytic sources)")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    images = () if args.images.strip() in ("", "none") else tuple(
        s.strip() for s in args.images.split(",") if s.strip())
    if args.workers < 0:
        raise InputError(f"--workers must be >= 0, got {args.workers}")
    if args.image_size < 8:
        raise InputError(f"--image-size must be >= 8, got {args.image_size}")
    rep = run_batch(args.inputs, args.out, methods=args.methods, workers=args.workers,
                    scheduler=args.scheduler, images=images, validation=args.validation,
                    image_size=args.image_size, k=args.folds, seed=args.seed, samples=args.samples,
                    progress=not args.no_progress)
    return 1 if rep.failed else 0
