"""``brdfactor bench NAME [-o OUT.json]``: benchmarks, one module each in
:mod:`brdfactor.bench` (``sources``, ``fit``, ``render``, ...).

Each bench module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> dict``; it prints its figures side by side (ours vs. a baseline, as a
ratio) and the dict is written as JSON to ``-o/--out`` (``--json`` is the old
spelling, kept). A module may define ``EXAMPLES`` (lines for its ``--help``).
"""
from __future__ import annotations

import argparse
import importlib
import json
import pkgutil

from .._io import write_text_atomic
from ._options import check_output, one_line_errors

EXAMPLES = """\
examples:
  brdfactor bench render -o bench-render.json      # factored vs Lambertian frame rate
  brdfactor bench fit -o bench-fit.json
  brdfactor bench sources
"""


def _bench_modules():
    pkg = importlib.import_module("brdfactor.bench")
    out = {}
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("_") or info.name == "tests":
            continue
        mod = importlib.import_module(f"brdfactor.bench.{info.name}")
        if hasattr(mod, "run"):
            out[getattr(mod, "NAME", info.name)] = mod
    return out


def register(sub):
    p = sub.add_parser("bench", help="run a benchmark and write its figures as JSON",
                       description="Benchmarks print their figures side by side and write JSON.",
                       epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    one_line_errors(p)
    bsub = p.add_subparsers(dest="bench", metavar="NAME")
    for name, mod in _bench_modules().items():
        examples = getattr(mod, "EXAMPLES", None) or (
            f"examples:\n  brdfactor bench {name}\n  brdfactor bench {name} -o bench-{name}.json\n")
        bp = bsub.add_parser(name, help=getattr(mod, "HELP", ""), description=getattr(mod, "HELP", None),
                             epilog=examples, formatter_class=argparse.RawDescriptionHelpFormatter)
        one_line_errors(bp)
        bp.add_argument("-o", "--out", "--json", dest="json", metavar="OUT.json",
                        help="write the results as JSON to OUT.json")
        mod.add_arguments(bp)
        bp.set_defaults(func=lambda args, mod=mod: _run(mod, args))
    p.set_defaults(func=lambda args: p.print_help() or 0)


def _run(mod, args) -> int:
    if args.json:
        check_output(args.json, "-o", suffixes=None)  # before the (long) run
    result = mod.run(args)
    if args.json:
        write_text_atomic(args.json, json.dumps(result, indent=2, default=float) + "\n")
        print(f"wrote {args.json}")
    return 0
