r"""Comparison baselines: separable BRDF approximations, in the same code as ours.

Each baseline fits a :class:`~.separable.SeparableBRDF`,
:math:`f \approx \sum_k g_k(u)\,h_k(v)`, read through the same hemisphere maps and GPU-exact
bilinear lookups as :class:`~brdfactor.factor.model.FactoredBRDF`:

``kautz1999-svd``         truncated SVD (Kautz & McCool 1999), signed beyond K = 1;
``kautz1999-normalized``  their normalized decomposition (one positive term);
``lawrence2004-nmf``      weighted non-negative factorization (Lawrence et al. 2004).

Equal storage: :meth:`Baseline.fit` with ``texel_budget`` picks the texture side with
:func:`equal_storage_resolution` (budget, 2K) — at the budget 2048 of a homomorphic
``pqp`` model at 32×32, a 1-term model uses 32×32 textures, a 4-term one 16×16.
Texel and byte counts are ``SeparableBRDF.texel_count`` / ``storage_bytes`` (see
:mod:`.separable`). Options passed through to the fits: ``param`` ("wiwo", "halfdiff",
"halfdiff-rus", "viewhalf"), ``map``, ``cosine`` / ``solid_angle`` / ``relative``
weights, ``invalid_pairs`` ("fill" or "mask"), and the NMF ``solver`` ("mu", "hals"),
``iters``, ``tol`` and ``seed`` — the fields of :class:`~.options.SeparableOptions`,
validated once when the fit starts.

Note: for an isotropic BRDF in (ωi, ωo) the leading singular values beyond the first
come in equal pairs (the cos/sin harmonics of φ, exchanged by the texel grid's 90°
symmetry; seen for σ2 = σ3), so an even K may keep an arbitrary half of a pair.

>>> from brdfactor.baselines import get_baseline
>>> model = get_baseline("kautz1999-svd").fit(source, terms=4, texel_budget=2048)  # doctest: +SKIP
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from ..base.registry import Registry
from ..errors import InputError
from .kautz1999 import fit_kautz_mccool
from .lawrence2004 import fit_lawrence
from .options import SeparableOptions
from .params import PARAMS, Parameterisation, get_param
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


#: name -> :class:`Baseline`
BASELINES = Registry("baseline", (
    Baseline("kautz1999-svd", "K-term truncated SVD of the sampled BRDF matrix (signed for K > 1)",
             "Kautz & McCool, Eurographics Rendering Workshop 1999", fit_kautz_mccool,
             {"method": "svd", "param": "wiwo"}),
    Baseline("kautz1999-normalized", "normalized decomposition: one positive separable term",
             "Kautz & McCool, Eurographics Rendering Workshop 1999", fit_kautz_mccool,
             {"method": "normalized", "param": "wiwo"}, max_terms=1),
    Baseline("lawrence2004-nmf", "K-term weighted non-negative matrix factorization",
             "Lawrence, Rusinkiewicz & Ramamoorthi, SIGGRAPH 2004", fit_lawrence,
             {"param": "wiwo", "solver": "mu"}, seeded=True),
))


def get_baseline(name) -> Baseline:
    """A baseline by name (see :data:`BASELINES`) or a :class:`Baseline` itself."""
    if isinstance(name, Baseline):
        return name
    return BASELINES[name]


def load(path) -> SeparableBRDF:
    """Read a separable model written by :meth:`SeparableBRDF.save`."""
    return SeparableBRDF.load(path)


__all__ = ["Baseline", "BASELINES", "get_baseline", "SeparableBRDF", "SeparableOptions",
           "equal_storage_resolution", "fit_kautz_mccool", "fit_lawrence", "PARAMS", "Parameterisation",
           "get_param", "load"]
