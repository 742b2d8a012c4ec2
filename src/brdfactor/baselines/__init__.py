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

from ..base.registry import Registry
from .base import Baseline
from .kautz1999 import fit_kautz_mccool
from .lawrence2004 import fit_lawrence
from .options import SeparableOptions
from .params import PARAMS, Parameterisation, get_param
from .separable import SeparableBRDF, equal_storage_resolution


#: name -> :class:`Baseline`, discovered from the modules of this package (their ``BASELINES``)
BASELINES = Registry("baseline", discover=(__name__, "BASELINES"))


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
