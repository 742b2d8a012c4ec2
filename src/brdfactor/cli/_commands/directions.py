"""``brdfactor directions``: drawing the pairs and writing them (the arguments:
:mod:`brdfactor.cli.directions`)."""
from __future__ import annotations

from ..._io import check_output_path, savez_atomic
from ...directions import merl_grid, sample_pairs
from ...errors import InputError
from ..directions import MAX_PAIRS, METHODS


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
