"""``brdfactor eval SOURCE (--in DIRS.npz | --pairs N) -o VALUES.npz``."""
from __future__ import annotations

import argparse

from .._io import check_output_path, load_npz, savez_atomic
from ..base.source import check_directions
from ..errors import FileFormatError, InputError
from ..registry import open_source
from .directions import add_pair_options, draw_pairs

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
    p.set_defaults(func=run)


def _directions(args):
    if (args.inp is None) == (args.pairs is None):
        raise InputError("give the directions with --in DIRS.npz or --pairs N (one of them)")
    if args.pairs is not None:
        wi, wo, _ = draw_pairs(args.pairs, args.method, args.seed, option="--pairs")
        return wi, wo
    z = load_npz(args.inp)
    for key in ("wi", "wo"):
        if key not in z:
            raise FileFormatError(args.inp, f"missing array {key!r} (has: {', '.join(z) or 'nothing'})")
    if z["wi"].dtype.kind not in "biuf" or z["wo"].dtype.kind not in "biuf":
        raise FileFormatError(args.inp, f"wi and wo must be real numbers, got {z['wi'].dtype} and "
                                        f"{z['wo'].dtype}")
    wi, wo = check_directions(z["wi"], z["wo"], where=args.inp)
    if len(wi) == 0:
        raise FileFormatError(args.inp, "holds no direction pairs (wi and wo are empty)")
    return wi, wo


def run(args) -> int:
    check_output_path(args.out)
    src = open_source(args.source)
    wi, wo = _directions(args)
    f = src.eval(wi, wo, check=False)
    savez_atomic(args.out, compress=args.compress, f=f, wi=wi, wo=wo)
    print(f"{args.out}: f {f.shape} from {src.name}")
    return 0
