r"""Memory of a fit, estimated before anything is allocated.

The ``fast`` solver holds the dense Gram :math:`G \in \mathbb{R}^{n\times n}` of the
:math:`n` unknowns (texels + 1), a Cholesky factor of the same size (float32 above
:data:`~brdfactor.factor.solvers.fast.DENSE64_MAX` unknowns), a second Gram per extra
accumulation thread while Grams are small, and for cross-validation (``lam="auto"``,
``cv``) a copy of the system; the iterative solvers (``qmr``, ``lsmr``) hold the sparse rows
(:math:`N` samples × taps) and their transpose instead. Both hold the samples themselves.
:func:`plan` compares the estimate with the limit (``FitConfig.max_memory``, default
:data:`DEFAULT_SHARE` of the memory available) and falls back from ``fast`` to the paper's
QMR when only that fits, or refuses with an error that says what would fit.
"""
from __future__ import annotations

import os

from ..errors import FitError, InputError
from .solvers.fast import DENSE64_MAX
from .system import CHUNK, _THREAD_GRAM_BYTES

#: share of the available memory a fit may use by default
DEFAULT_SHARE = 0.75
#: bytes per row of the fit's data: wi, wo, log f, weights (3 each, float64), group, and
#: the transient copies of gathering, masking and rotating them
ROW_BYTES = 8 * (3 + 3 + 3 + 3 + 1) * 2
#: bytes per non-zero of a sparse rows matrix (value, column index, and scipy's copies)
NNZ_BYTES = 12 * 3


def available_memory() -> int:
    """Bytes of memory available now (``MemAvailable`` of /proc/meminfo, else the physical memory)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def limit(max_memory) -> int:
    """The memory limit of a fit: *max_memory* bytes, or DEFAULT_SHARE of what is available."""
    return int(max_memory) if max_memory is not None else int(DEFAULT_SHARE * available_memory())


def estimate(problem, rows: int, solver: str, cross_validation: bool = False) -> int:
    """Peak bytes of a fit of *rows* samples on *problem* with *solver* (module docstring)."""
    n = problem.n_unknowns
    data = int(rows) * ROW_BYTES
    if solver == "fast":
        gram = 8 * n * n
        factor = gram if n <= DENSE64_MAX else gram // 2
        threads = gram if gram <= _THREAD_GRAM_BYTES else 0
        taps = 2 * CHUNK * problem.n_taps * 16
        return data + gram + factor + threads + taps + (gram if cross_validation else 0)
    nnz = int(rows) * problem.n_taps
    return data + nnz * NNZ_BYTES + 8 * n * 12


def _human(nbytes: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if abs(nbytes) < 1024 or unit == "TiB":
            return f"{nbytes:.0f} {unit}" if unit == "B" else f"{nbytes:.1f} {unit}"
        nbytes /= 1024
    return f"{nbytes:.1f} TiB"


def plan(problem, rows: int, config) -> tuple:
    """The solver a fit will use within its memory limit: ``(solver, note or None)``.

    Raises
    ------
    FitError
        When neither the requested solver nor (for ``fast``) the iterative fallback fits,
        naming the estimate, the limit and what to change.
    """
    cap = limit(config.max_memory)
    cv = config.lam == "auto" or bool(config.cv)
    need = estimate(problem, rows, config.solver, cv)
    if need <= cap:
        return config.solver, None
    if config.solver == "fast":
        alt = estimate(problem, rows, "qmr")
        if alt <= cap:
            return "qmr", (f"the dense solve needs about {_human(need)} (limit {_human(cap)}): "
                           f"solved with the iterative qmr solver instead ({_human(alt)})")
    sizes = "+".join(f"{h}x{w}" for h, w in problem.sizes)
    raise FitError(f"a {config.solver} fit of {rows} samples with textures {sizes} ({problem.n_unknowns} "
                   f"unknowns) needs about {_human(need)}, more than the limit of {_human(cap)}; use a "
                   "smaller --resolution or fewer --samples, or raise --max-memory")


def parse_bytes(text: str) -> int:
    """``"8G"``, ``"512M"``, ``"1.5GiB"``, ``"1000000"`` -> bytes."""
    t = str(text).strip().upper().replace("IB", "").rstrip("B")
    scale = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}
    try:
        if t and t[-1] in scale:
            value = float(t[:-1]) * scale[t[-1]]
        else:
            value = float(t)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise InputError(f"--max-memory must be a size such as 8G or 512M, got {text!r}")
    return int(value)
