"""Parsers of command-line values shared by several subcommands.

>>> parse_size("1280x1024")
(1280, 1024)
>>> parse_size("12by12")
Traceback (most recent call last):
...
brdfactor.errors.SpecError: --size '12by12': expected WIDTHxHEIGHT, e.g. 1280x1024
"""
from __future__ import annotations

from ..errors import SpecError


def parse_size(text: str, option: str = "--size", *, minimum: int = 1, maximum: int = 8192) -> tuple:
    """``"WIDTHxHEIGHT"`` -> ``(width, height)``, each within *minimum*..*maximum*.

    Errors name *option* and the expected form.
    """
    try:
        w, h = (int(x) for x in str(text).lower().split("x"))
    except ValueError:
        raise SpecError(f"{option} {text!r}: expected WIDTHxHEIGHT, e.g. 1280x1024") from None
    if not (minimum <= w <= maximum and minimum <= h <= maximum):
        raise SpecError(f"{option} {text!r}: width and height must be within {minimum}..{maximum}")
    return w, h
