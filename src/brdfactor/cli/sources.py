"""``brdfactor sources``: list file formats, analytic models and presets."""
from __future__ import annotations

import argparse

from ._parser import runs

EXAMPLES = """\
examples:
  brdfactor sources
  brdfactor sources --json | python -m json.tool
  brdfactor info ../shared/data/merl-nbrdf/brass.h5?phi_d=raw   # a reader option from the list
"""


def register(sub):
    p = sub.add_parser("sources", help="list file formats, analytic models and presets",
                       description="List the file formats brdfactor reads, the analytic models "
                                   "with their parameters (defaults and valid ranges), and presets. "
                                   "A file spec is PATH, PATH?option=value,option2=value2 (reader "
                                   "options, listed under each format) and/or PATH#MEMBER "
                                   "(e.g. abrdf.dat#5); the canonical order is PATH?OPTIONS#MEMBER.",
                       epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=runs("brdfactor.cli._commands.sources:run"))
