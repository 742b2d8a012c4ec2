"""``brdfactor eval``: reading the directions, evaluating, writing the values (the
arguments: :mod:`brdfactor.cli.eval`)."""
from __future__ import annotations

from ..._io import check_output_path, load_npz, savez_atomic
from ...base.source import check_directions
from ...errors import FileFormatError, InputError
from ...registry import open_source
from .directions import draw_pairs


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
