"""``brdfactor eval SOURCE --in DIRS.npz --out VALUES.npz``."""
from __future__ import annotations

from .._io import load_npz, savez_atomic
from ..base.source import check_directions
from ..errors import FileFormatError
from ..registry import open_source


def register(sub):
    p = sub.add_parser("eval", help="evaluate a source (or factor file) at given directions",
                       description="Evaluate any BRDF source at the wi, wo arrays of an .npz file "
                                   "and write f (N, 3) to another .npz (also holding wi, wo).")
    p.add_argument("source", help="file, PATH#MEMBER, or MODEL:param=value,...")
    p.add_argument("--in", dest="inp", required=True, metavar="DIRS.npz",
                   help=".npz with wi (N, 3) and wo (N, 3), unit vectors in the local frame")
    p.add_argument("--out", required=True, metavar="VALUES.npz", help="output .npz with f (N, 3)")
    p.set_defaults(func=run)


def run(args) -> int:
    src = open_source(args.source)
    z = load_npz(args.inp)
    for key in ("wi", "wo"):
        if key not in z:
            raise FileFormatError(args.inp, f"missing array {key!r} (has: {', '.join(z) or 'nothing'})")
    wi, wo = check_directions(z["wi"], z["wo"], where=args.inp)
    f = src.eval(wi, wo, check=False)
    savez_atomic(args.out, f=f, wi=wi, wo=wo)
    print(f"{args.out}: f {f.shape} from {src.name}")
    return 0
