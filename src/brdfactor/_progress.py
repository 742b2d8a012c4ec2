"""Progress bars: one helper for every long step (tqdm, or nothing when off).

tqdm is imported with the first bar drawn, not with this module: ``import tqdm.auto``
takes 0.1-0.2 s (importlib.metadata for its version, asyncio), which every command would
pay at start-up, and most draw no bar (``eval``, ``info``, a fit without a terminal).

>>> with progress_bar(False, total=10, desc="fitting") as bar:
...     bar.update(10)
"""
from __future__ import annotations


def _tqdm():
    """tqdm's bar class (the notebook one in Jupyter), imported on first use."""
    from tqdm.auto import tqdm
    return tqdm


class _NoBar:
    """Stands in for a tqdm bar when progress is off: every call does nothing."""

    n = 0

    def update(self, n=1):
        pass

    def close(self):
        pass

    def set_postfix_str(self, *args, **kwargs):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def __bool__(self) -> bool:  # "if bar:" tells a real bar from none
        return False


NO_BAR = _NoBar()


def progress_bar(enabled, total=None, desc: str = "", unit: str = "", leave: bool = False):
    """A tqdm bar when *enabled*, else :data:`NO_BAR` (same methods, no output).

    Bars are transient (``leave=False``) by default: nothing is left at 0 % or 100 %
    in the terminal after the step ends.
    """
    if not enabled:
        return NO_BAR
    return _tqdm()(total=total, desc=desc, unit=unit, leave=leave, dynamic_ncols=True)


def progress_iter(iterable, enabled, desc: str = "", unit: str = "", total=None, leave: bool = False):
    """*iterable* wrapped in a tqdm bar when *enabled*, else unchanged."""
    if not enabled:
        return iterable
    return _tqdm()(iterable, desc=desc, unit=unit, total=total, leave=leave, dynamic_ncols=True)
