"""``brdfactor directions N -o DIRS.npz``: direction pairs for ``brdfactor eval --in``.

Draws N (wi, wo) pairs of hemisphere directions (uniform in solid angle, cosine-weighted
or stratified; reproducible with ``--seed``), or the 1,458,000 bin centres of the MERL
grid (``merl``), and writes them as an ``.npz`` with ``wi`` and ``wo`` (N, 3), unit
vectors in the local frame (z the normal).
"""
from __future__ import annotations

import argparse

from ._parser import runs

#: most pairs drawn in one command (~1 GB of float64 directions and values)
MAX_PAIRS = 20_000_000
METHODS = ("uniform", "cosine", "stratified")

EXAMPLES = """\
examples:
  brdfactor directions 100000 --seed 1 -o dirs.npz
  brdfactor directions 50000 --method cosine -o cos.npz
  brdfactor directions merl -o merl-grid.npz        # the 1,458,000 MERL bin centres
"""


def register(sub):
    p = sub.add_parser("directions", help="write direction pairs (random or the MERL grid) to an .npz",
                       description=__doc__.split("\n\n", 1)[1],
                       epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("count", metavar="N", help=f"number of pairs (1..{MAX_PAIRS:,}), or 'merl' for the "
                                               "MERL grid's bin centres")
    p.add_argument("-o", "--out", required=True, metavar="DIRS.npz", help="output .npz with wi, wo (N, 3)")
    add_pair_options(p)
    p.add_argument("--compress", action="store_true",
                   help="compress the .npz (smaller, several times slower to write; default off)")
    p.set_defaults(func=runs("brdfactor.cli._commands.directions:run"))


def add_pair_options(p) -> None:
    """``--method`` and ``--seed`` (shared with ``brdfactor eval --pairs``)."""
    p.add_argument("--method", default="uniform", metavar="{" + ",".join(METHODS) + "}",
                   help="distribution of each direction: uniform in solid angle (default), "
                        "cosine-weighted, or stratified")
    p.add_argument("--seed", default="0", metavar="S", help="random seed, an integer >= 0 (default 0)")
