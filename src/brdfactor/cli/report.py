"""``brdfactor report SOURCE... -o DIR``: the results report, a static offline HTML page.

Fits every method (``--methods``, default ``paper,best,svd1,normalized``; all at equal
storage, :mod:`brdfactor.evaluation.methods`) to each source and writes
``DIR/index.html`` with PNG figures in ``DIR/img/``: factor maps and α, BRDF slices,
error vs λ and resolution, rendered comparisons and the metrics table
(:mod:`brdfactor.evaluation.report`). Every option and source is checked before the
first fit; a bad one is a one-line error (exit status 2) and nothing is created.
"""
from __future__ import annotations

import argparse

from ..errors import InputError
from ..evaluation.batch import IMAGE_SIDE, MAX_PAIRS, VALIDATION_PAIRS, check_int
from ..evaluation.methods import METHODS
from ..evaluation.report import REPORT_METHODS, build_report
from .batch import parse_image_size, parse_samples

EXAMPLES = """\
examples:
  brdfactor report satin ../shared/data/curet/abrdf.dat#5 -o report/
  brdfactor report ../shared/data/rgl/chm_mint_rgb.bsdf -o mint/ --methods paper,best,nmf --size 384x384
  brdfactor report ggx:alpha=0.2 -o quick/ --no-sweeps --no-gpu --samples 20000 --no-progress
  brdfactor report gold.h5 -o gold/ --storage benchmarks/storage.json   # + error vs storage
"""


def register(sub):
    p = sub.add_parser("report", help="fit, compare and write an HTML results report",
                       description=__doc__.split("\n\n")[0], epilog=EXAMPLES,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    # options are parsed in run(): a bad value is one clean line (exit 2), not a usage dump
    p.add_argument("sources", nargs="*", metavar="SOURCE",
                   help="file, PATH#MEMBER, preset or MODEL:param=value,...")
    p.add_argument("-o", "--out", "--output", dest="out", default=None, metavar="DIR",
                   help="output folder: new, empty, or an earlier report's (DIR/index.html, DIR/img/) (required)")
    p.add_argument("--methods", default=",".join(REPORT_METHODS),
                   help=f"comma-separated methods, or 'all' (default {','.join(REPORT_METHODS)}; "
                        f"choices: {', '.join(METHODS.choices)})")
    p.add_argument("--size", default="256x256", metavar="WxH",
                   help=f"rendered image size, WIDTHxHEIGHT (or a side), each {IMAGE_SIDE[0]}..{IMAGE_SIDE[1]} "
                        "(default 256x256)")
    p.add_argument("--samples", default="50000", metavar="N",
                   help=f"random pairs of the homomorphic fits, 1..{MAX_PAIRS:,}, or 'default' for the "
                        "method's own, 200000 (default 50000)")
    p.add_argument("--validation", default=str(VALIDATION_PAIRS), metavar="N",
                   help="fresh random direction pairs on which each stored (8-bit) model is compared with "
                        f"an analytic or dense source, 1..{MAX_PAIRS:,} (default {VALIDATION_PAIRS}, as batch "
                        "and fit; scattered data are compared on held-out measurements)")
    p.add_argument("--seed", default="0", metavar="N", help="seed of sampling and validation, >= 0 (default 0)")
    p.add_argument("--no-sweeps", action="store_true", help="skip the λ and resolution sweeps")
    p.add_argument("--storage", default=None, metavar="JSON",
                   help="add the error-vs-storage figure of a `brdfactor bench storage -o JSON` result")
    p.add_argument("--no-gpu", action="store_true", help="do not render Venus on the GPU (sphere only)")
    p.add_argument("--no-progress", "--quiet", dest="no_progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    if not args.sources:
        raise InputError("no SOURCE given (file, PATH#MEMBER, preset or MODEL:param=value,...; see --help)")
    if args.out is None:
        raise InputError("-o/--out DIR is required (the output folder)")
    res = build_report(args.sources, args.out, methods=args.methods, size=parse_image_size(args.size),
                       gpu=not args.no_gpu, seed=check_int(args.seed, "--seed", 0, 2 ** 63 - 1),
                       samples=parse_samples(args.samples),
                       validation=check_int(args.validation, "--validation", 1, MAX_PAIRS, "fresh validation pairs"),
                       do_sweeps=not args.no_sweeps, progress=not args.no_progress, storage=args.storage)
    print(f"{res['index']}: {len(res['materials'])} material(s), "
          f"{len(res['materials'][0]['methods'])} method(s), {res['total_s']:.1f} s")
    for mat in res["materials"]:
        for name, m in mat["methods"].items():
            rel = m.get("rel_rms")
            print(f"  {mat['name']:<24} {name:<12} rel RMS {rel:.4f}" if rel is not None else
                  f"  {mat['name']:<24} {name:<12}", f" PSNR {m['psnr']:.2f} dB" if m.get("psnr") else "")
    return 0
