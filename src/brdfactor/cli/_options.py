"""Parsers and checks of command-line values shared by several subcommands.

>>> parse_size("1280x1024")
(1280, 1024)
>>> parse_size("12by12")
Traceback (most recent call last):
...
brdfactor.errors.SpecError: --size '12by12': expected WIDTHxHEIGHT, e.g. 1280x1024
>>> parse_exposure("auto"), parse_exposure("2.5")
('auto', 2.5)
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from .._io import check_output_path
from ..errors import SpecError
from ._parser import one_line_errors  # noqa: F401  (here too, for the subcommands)

#: the most pixels of an image (4096x4096): bounds the memory (GPU targets, G-buffers,
#: CPU shading) to a few GB and the CPU reference's time to about a minute
MAX_PIXELS = 4096 * 4096
#: numeric exposures must be within this range (2^-40 .. 2^40)
EXPOSURE_RANGE = (2.0 ** -40, 2.0 ** 40)


def parse_size(text: str, option: str = "--size", *, minimum: int = 1, maximum: int = 8192,
               max_pixels: int = MAX_PIXELS) -> tuple:
    """``"WIDTHxHEIGHT"`` -> ``(width, height)``, each within *minimum*..*maximum* and
    ``width·height <= max_pixels``. Errors name *option* and the expected form."""
    try:
        w, h = (int(x) for x in str(text).lower().replace("×", "x").split("x"))
    except ValueError:
        raise SpecError(f"{option} {text!r}: expected WIDTHxHEIGHT, e.g. 1280x1024") from None
    if not (minimum <= w <= maximum and minimum <= h <= maximum):
        raise SpecError(f"{option} {text!r}: width and height must be within {minimum}..{maximum}")
    if w * h > max_pixels:
        raise SpecError(f"{option} {text!r}: {w * h:,} pixels; at most {max_pixels:,} "
                        f"(e.g. {math.isqrt(max_pixels)}x{math.isqrt(max_pixels)})")
    return w, h


def parse_exposure(text, option: str = "--exposure"):
    """``"auto"`` or a positive finite multiplier within :data:`EXPOSURE_RANGE`."""
    t = str(text).strip().lower()
    if t == "auto":
        return "auto"
    try:
        x = float(t)
    except ValueError:
        raise SpecError(f"{option} {text!r}: expected 'auto' or a positive number, e.g. 1.5") from None
    lo, hi = EXPOSURE_RANGE
    if not (math.isfinite(x) and lo <= x <= hi):
        raise SpecError(f"{option} must be 'auto' or a positive number within 2^-40..2^40, got {text}")
    return x


def check_output(path, option: str = "-o", suffixes=(".png",)) -> Path:
    """Refuse, before any work, an output that cannot be written: a wrong suffix, what
    :func:`brdfactor._io.check_output_path` refuses (an existing folder, a parent that is a
    file, an invalid path), a folder without write permission, an over-long name.
    (Missing parent folders are fine: they are created.)"""
    text = os.fspath(path)
    p = Path(text)
    if suffixes and p.suffix.lower() not in suffixes:
        raise SpecError(f"{option} {text!r}: the output must be a {' or '.join(suffixes)} file")
    if text.endswith(os.sep):
        raise SpecError(f"{option} {text!r}: is a folder; give a file name")
    check_output_path(p)  # what atomic_path would refuse: a folder, a parent that is a file, ...
    try:
        parent = p.parent
        while not parent.exists():
            parent = parent.parent
        if not os.access(parent, os.W_OK | os.X_OK):
            raise SpecError(f"{option} {text!r}: cannot write into {parent} (permission denied)")
        if len(p.name.encode()) > 200:
            raise SpecError(f"{option}: the file name is too long ({len(p.name.encode())} bytes; at most 200)")
    except OSError as exc:
        raise SpecError(f"{option} {text[:80]!r}: not a usable path ({exc.strerror or exc})") from None
    return p


def check_writable_folder(path, option: str = "-o") -> Path:
    """Refuse an output *folder* that exists as a file or cannot be created or written."""
    text = os.fspath(path)
    p = Path(text)
    try:
        anc = p
        while not anc.exists():
            anc = anc.parent
        if not anc.is_dir():
            raise SpecError(f"{option} {text!r}: {anc} is a file, not a folder")
        if not os.access(anc, os.W_OK | os.X_OK):
            raise SpecError(f"{option} {text!r}: cannot write into {anc} (permission denied)")
    except OSError as exc:
        raise SpecError(f"{option} {text[:80]!r}: not a usable path ({exc.strerror or exc})") from None
    return p
