"""``brdfactor eval SOURCE (--in DIRS.npz | --pairs N) -o VALUES.npz``."""
from __future__ import annotations

import argparse

from ._parser import runs
from .directions import add_pair_options

EXAMPLES = """\
examples:
  brdfactor directions 100000 --seed 1 -o dirs.npz && brdfactor eval ggx:alpha=0.2 --in dirs.npz -o f.npz
  brdfactor eval ../shared/data/merl-nbrdf/brass.h5?phi_d=raw --pairs 1000000 --seed 3 -o brass.npz
  brdfactor eval satin --pairs merl -o satin-grid.npz --compress
"""


def register(sub):
    p = sub.add_parser("eval", help="evaluate a source (or factor file) at given or drawn directions",
                       description="Evaluate any BRDF source at the wi, wo arrays of an .npz file "
                                   "(--in; make one with `brdfactor directions`) or at N pairs drawn "
                                   "here (--pairs), and write f (N, 3), wi and wo to an .npz "
                                   "(uncompressed unless --compress).",
                       epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", help="file, PATH?option=value, PATH#MEMBER, or MODEL:param=value,...")
    p.add_argument("--in", dest="inp", metavar="DIRS.npz",
                   help=".npz with wi (N, 3) and wo (N, 3), unit vectors in the local frame")
    p.add_argument("--pairs", metavar="N", help="instead of --in: draw N pairs (see --method, --seed), "
                                                "or 'merl' for the MERL grid's bin centres")
    add_pair_options(p)
    p.add_argument("-o", "--out", required=True, metavar="VALUES.npz",
                   help="output .npz with f (N, 3), wi and wo")
    p.add_argument("--compress", action="store_true",
                   help="compress the .npz (smaller, several times slower to write; default off)")
    p.set_defaults(func=runs("brdfactor.cli._commands.eval:run"))
