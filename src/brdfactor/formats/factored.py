"""brdfactor's own factor file (``.bfac``) as a source format.

The format is specified in :mod:`brdfactor.factor.io`; a factor file opens as the
:class:`~brdfactor.factor.model.FactoredBRDF` it holds, so ``open_source("x.bfac")``
evaluates, renders and compares like any other source. (The 2001 database layout
is registered by :mod:`brdfactor.formats.shmedia2001`.)
"""
from __future__ import annotations

from pathlib import Path

from ..factor.io import MAGIC, load
from ..registry import Format


def _sniff(path: Path, head: bytes) -> bool:
    return head.startswith(MAGIC)


def _open(path: Path, member):
    return load(path)


FORMATS = [Format(
    name="bfac",
    description="brdfactor factor file: layout, maps, α and textures of a factored BRDF",
    extensions=(".bfac",),
    sniff=_sniff,
    magic=(MAGIC,),
    open=_open,
    priority=20,
    reference="McCool, Ang & Ahmad, Homomorphic Factorization of BRDFs for High-Performance "
              "Rendering, SIGGRAPH 2001 (the model); format: brdfactor.factor.io",
)]
