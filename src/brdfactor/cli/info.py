"""``brdfactor info SOURCE [--json]``: describe a source or factor file.

For every source: name, kind, format, flags (isotropic, reciprocal, measured); for
measured sources the sample count and the invalid-measurement counts; for factored
models (``.bfac`` files, 2001 database materials) the layout, maps, resolutions, α,
texture storage and the provenance ``meta`` (λ, solver, errors, times when present).
"""
from __future__ import annotations

import argparse

from ._parser import runs

EXAMPLES = """\
examples:
  brdfactor info ../shared/data/curet/abrdf.dat#leather
  brdfactor info ../shared/data/merl-nbrdf/brass.h5?phi_d=raw
  brdfactor info satin.bfac --json
"""


def register(sub):
    p = sub.add_parser("info", help="describe a source or factor file",
                       description="Describe any source (file, PATH#MEMBER, MODEL:k=v): its kind "
                                   "and flags, measurement counts for measured data, and for "
                                   "factored models the layout, maps, resolutions, alpha, storage "
                                   "and provenance (lambda, solver, errors, times).",
                       epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", help="file, folder, PATH#MEMBER, or MODEL:param=value,...")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=runs("brdfactor.cli._commands.info:run"))
