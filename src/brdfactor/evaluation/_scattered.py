"""Which validation protocol a source gets: scattered measurements or fresh pairs.

Shared by :mod:`.methods` (scattered sources get their own fit options) and
:mod:`.evaluate` (they are cross-validated), so neither imports the other for it. The
test and its threshold live in one place, :mod:`brdfactor.base.source`.
"""
from __future__ import annotations

from ..base.source import SCATTERED_MAX, is_scattered

__all__ = ["SCATTERED_MAX", "is_scattered"]
