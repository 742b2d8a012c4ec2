"""The baseline interface: :class:`Baseline`, a named separable fit with default options.

A baseline module (``kautz1999.py``, ``lawrence2004.py``, ...) lists its baselines in
``BASELINES = (Baseline(...),)``; they are registered by discovery in
:data:`brdfactor.baselines.BASELINES`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from ..errors import InputError
from .separable import SeparableBRDF, equal_storage_resolution


@dataclass(frozen=True)
class Baseline:
    """A named baseline: ``fit(source, **kw) -> SeparableBRDF`` with default options.

    ``seeded``: whether the fit takes a ``seed`` (random initial factors); a caller that
    seeds its methods passes one only then.
    """

    name: str
    description: str
    reference: str
    _fit: Callable
    defaults: dict = field(default_factory=dict)
    max_terms: int | None = None
    seeded: bool = False

    def n_textures(self, terms: int = 1) -> int:
        """Textures of a *terms*-term model (g and h per term)."""
        return 2 * int(terms)

    def fit(self, source, *, terms: int = 1, texel_budget: int | None = None,
            resolution: int | None = None, **kw) -> SeparableBRDF:
        """Fit *source*. Give either ``resolution`` (texture side) or ``texel_budget``
        (total texels of the 2K textures, per channel; default resolution 32)."""
        if self.max_terms is not None and terms > self.max_terms:
            raise InputError(f"{self.name} has at most {self.max_terms} term(s), got {terms}")
        if texel_budget is not None and resolution is not None:
            raise InputError("give resolution or texel_budget, not both")
        if texel_budget is not None:
            resolution = equal_storage_resolution(texel_budget, self.n_textures(terms))
        opts = {**self.defaults, **kw}
        model = self._fit(source, terms=terms, resolution=32 if resolution is None else resolution,
                          **opts)
        model.meta["baseline"] = self.name
        if texel_budget is not None:
            model.meta["texel_budget"] = int(texel_budget)
        return model
