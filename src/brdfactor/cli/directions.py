"""``brdfactor directions N -o DIRS.npz``: direction pairs for ``brdfactor eval --in``.

Draws N (wi, wo) pairs of hemisphere directions (uniform in solid angle, cosine-weighted
or stratified; reproducible with ``--seed``), or the 1,458,000 bin centres of the MERL
grid (``merl``), and writes them as an ``.npz`` with ``wi`` and ``wo`` (N, 3), unit
vectors in the local frame (z the normal).
"""
from __future__ import annotations

import argparse

from .._io import check_output_path, savez_atomic
from ..directions import merl_grid, sample_pairs
from ..errors import InputError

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
    p.set_defaults(func=run)


def add_pair_options(p) -> None:
    """``--method`` and ``--seed`` (shared with ``brdfactor eval --pairs``)."""
    p.add_argument("--method", default="uniform", metavar="{" + ",".join(METHODS) + "}",
                   help="distribution of each direction: uniform in solid angle (default), "
                        "cosine-weighted, or stratified")
    p.add_argument("--seed", default="0", metavar="S", help="random seed, an integer >= 0 (default 0)")


def _int(text, option: str, lo: int, hi: int) -> int:
    try:
        value = int(str(text).strip().replace("_", ""))
    except ValueError:
        raise InputError(f"{option} {text!r}: not an integer") from None
    if not lo <= value <= hi:
        raise InputError(f"{option} {value}: must be within {lo:,}..{hi:,}")
    return value


def draw_pairs(count, method: str = "uniform", seed="0", option: str = "N"):
    """``(wi, wo, label)`` for the CLI's ``N`` (or ``"merl"``), ``--method`` and ``--seed``,
    validated (clean :class:`~brdfactor.errors.InputError` on a bad value)."""
    if str(count).strip().lower() in ("merl", "merl-grid"):
        wi, wo = merl_grid()[:2]
        return wi, wo, "the MERL grid's bin centres"
    n = _int(count, option, 1, MAX_PAIRS)
    if method not in METHODS:
        raise InputError(f"--method {method!r}: valid choices: {', '.join(METHODS)}")
    s = _int(seed, "--seed", 0, 2**63 - 1)
    wi, wo = sample_pairs(n, method=method, seed=s)
    return wi, wo, f"{method} pairs, seed {s}"


def run(args) -> int:
    check_output_path(args.out)
    wi, wo, label = draw_pairs(args.count, args.method, args.seed)
    savez_atomic(args.out, compress=args.compress, wi=wi, wo=wo)
    print(f"{args.out}: {len(wi):,} direction pairs ({label})")
    return 0
