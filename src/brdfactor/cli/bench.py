"""``brdfactor bench NAME [--json OUT]``: benchmarks, one module each in
:mod:`brdfactor.bench` (``sources``, ``fit``, ``render``, ...).

Each bench module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> dict``; it prints its figures side by side (ours vs. a baseline, as a
ratio) and the dict is written as JSON to ``--json``.
"""
from __future__ import annotations

import importlib
import json
import pkgutil

from .._io import write_text_atomic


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
                       description="Benchmarks print their figures side by side and write JSON.")
    bsub = p.add_subparsers(dest="bench", metavar="NAME")
    for name, mod in _bench_modules().items():
        bp = bsub.add_parser(name, help=getattr(mod, "HELP", ""))
        bp.add_argument("--json", metavar="OUT", help="write the results as JSON to OUT")
        mod.add_arguments(bp)
        bp.set_defaults(func=lambda args, mod=mod: _run(mod, args))
    p.set_defaults(func=lambda args: p.print_help() or 0)


def _run(mod, args) -> int:
    result = mod.run(args)
    if args.json:
        write_text_atomic(args.json, json.dumps(result, indent=2, default=float) + "\n")
        print(f"wrote {args.json}")
    return 0
