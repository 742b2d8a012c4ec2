"""Thread helpers: limit the BLAS threads of SciPy's LAPACK for small factorizations,
and share row chunks of a numpy computation between the cores.

On an oversubscribed machine OpenBLAS worker threads busy-wait for cores and a
small Cholesky can run 10–40× slower multi-threaded than on one thread (measured
here: 513² in 0.55 s vs 0.01 s). The ``fast`` solver therefore factors small
systems (float64 path, up to 4096 unknowns) on one thread; large ones keep the
library's default. ``threadpoolctl`` is a core dependency, so this always works.
"""
from __future__ import annotations

import contextlib
import os
from concurrent.futures import ThreadPoolExecutor

from threadpoolctl import threadpool_limits


@contextlib.contextmanager
def blas_threads(n: int):
    """Run the block with at most *n* BLAS threads."""
    with threadpool_limits(limits=n, user_api="blas"):
        yield


def cores() -> int:
    """Cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def map_rows(fn, n: int, chunk: int, out, *, threads: int | None = None) -> None:
    """``out[s:e] = fn(s, e)`` for the row chunks ``[s, e)`` of ``range(n)``, shared out
    between *threads* (default: the cores, at most 4) Python threads.

    For numpy work that releases the GIL (matmuls, ufunc loops on large arrays): each
    thread takes every *threads*-th chunk, so the work is fixed per thread. One thread
    (or one chunk) runs in the caller's thread.
    """
    starts = list(range(0, n, chunk))
    threads = max(1, min(threads or min(cores(), 4), len(starts)))

    def work(k):
        for s in starts[k::threads]:
            e = min(s + chunk, n)
            out[s:e] = fn(s, e)

    if threads == 1:
        work(0)
        return
    with ThreadPoolExecutor(threads) as ex:
        list(ex.map(work, range(threads)))
