"""``brdfactor report SOURCE... -o DIR``: the results report, a static offline HTML page.

Fits every method (``--methods``, default ``paper,svd1,normalized``; all at equal
storage, :mod:`brdfactor.evaluation.methods`) to each source and writes
``DIR/index.html`` with PNG figures in ``DIR/img/``: factor maps, BRDF slices, error
vs λ and resolution, rendered comparisons and the metrics table
(:mod:`brdfactor.evaluation.report`).
"""
from __future__ import annotations

from ..errors import InputError
from ..evaluation.methods import METHODS
from ..evaluation.report import REPORT_METHODS, build_report


def register(sub):
    p = sub.add_parser("report", help="fit, compare and write an HTML results report",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("sources", nargs="+", metavar="SOURCE",
                   help="file, PATH#MEMBER, preset or MODEL:param=value,...")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output folder (DIR/index.html, DIR/img/)")
    p.add_argument("--methods", default=",".join(REPORT_METHODS),
                   help=f"comma-separated methods, or 'all' (default {','.join(REPORT_METHODS)}; "
                        f"choices: {', '.join(METHODS.choices)})")
    p.add_argument("--size", type=int, default=256, help="rendered image side in pixels (default 256)")
    p.add_argument("--samples", type=int, default=50_000,
                   help="random pairs of the homomorphic fits (default 50000; 0 = the method's default)")
    p.add_argument("--validation", type=int, default=20_000, help="fresh validation pairs (default 20000)")
    p.add_argument("--seed", type=int, default=0, help="seed of sampling and validation (default 0)")
    p.add_argument("--no-sweeps", action="store_true", help="skip the λ and resolution sweeps")
    p.add_argument("--no-gpu", action="store_true", help="do not render Venus on the GPU (sphere only)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.samples < 0 or args.validation <= 0:
        raise InputError("--samples must be >= 0 and --validation > 0")
    res = build_report(args.sources, args.out, methods=args.methods, size=args.size, gpu=not args.no_gpu,
                       seed=args.seed, samples=args.samples or None, validation=args.validation,
                       do_sweeps=not args.no_sweeps, progress=not args.quiet)
    print(f"{res['index']}: {len(res['materials'])} material(s), "
          f"{len(res['materials'][0]['methods'])} method(s), {res['total_s']:.1f} s")
    for mat in res["materials"]:
        for name, m in mat["methods"].items():
            rel = m.get("rel_rms")
            print(f"  {mat['name']:<24} {name:<12} rel RMS {rel:.4f}" if rel is not None else
                  f"  {mat['name']:<24} {name:<12}", f" PSNR {m['psnr']:.2f} dB" if m.get("psnr") else "")
    return 0
