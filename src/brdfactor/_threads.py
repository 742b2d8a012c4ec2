"""Limit the BLAS threads of SciPy's LAPACK for small factorizations.

On an oversubscribed machine OpenBLAS worker threads busy-wait for cores and a
small Cholesky can run 10–40× slower multi-threaded than on one thread (measured
here: 513² in 0.55 s vs 0.01 s). The ``fast`` solver therefore factors small
systems (float64 path, up to 4096 unknowns) on one thread; large ones keep the
library's default. ``threadpoolctl`` is a core dependency, so this always works.
"""
from __future__ import annotations

import contextlib

from threadpoolctl import threadpool_limits


@contextlib.contextmanager
def blas_threads(n: int):
    """Run the block with at most *n* BLAS threads."""
    with threadpool_limits(limits=n, user_api="blas"):
        yield
