"""The top-level API: the edge where specs become sources.

Library functions below this layer (:func:`brdfactor.factor.fit.fit`, the evaluation,
the methods) take :class:`~brdfactor.base.source.BRDFSource` objects; the functions here
and the command line accept any spec that :func:`~brdfactor.registry.open_source` does.
"""
from __future__ import annotations

from .base.source import SampleSet
from .factor.auto import DEFAULT_BUDGET, auto_fit
from .factor.fit import fit as _factor_fit
from .factor.config import FitConfig
from .factor.io import load as load_factored
from .factor.model import FactoredBRDF
from .registry import open_source

__all__ = ["fit", "fit_auto", "load_factored", "FitConfig", "FactoredBRDF"]


def fit(source, config: FitConfig | None = None, **kw) -> FactoredBRDF:
    r"""Factor a BRDF into positive texture maps (McCool, Ang & Ahmad 2001):
    :func:`brdfactor.factor.fit.fit` of ``open_source(source)``.

    .. math:: f(\omega_i, \omega_o) \approx \alpha \prod_j T_{t(j)}(\pi_j(\omega_i, \omega_o))

    Parameters
    ----------
    source : str, os.PathLike, BRDFSource or SampleSet
        A spec (file, ``PATH#MEMBER``, ``MODEL:param=value,...``) or a source.
    config : FitConfig, optional
    **kw
        :class:`FitConfig` fields and the keywords of :func:`brdfactor.factor.fit.fit`
        (``samples``, ``progress``).

    Returns
    -------
    FactoredBRDF
        With its :class:`~brdfactor.factor.report.FitReport` as ``report``.

    Examples
    --------
    >>> import brdfactor
    >>> fac = brdfactor.fit("satin", resolution=8, samples=3000, validation=1000, progress=False)
    >>> fac.layout.name, fac.interpolation, fac.storage_8bit
    ('pqp', 'log', 'log8')
    >>> fac.report.samples, fac.report.lam
    (3000, 0.1)
    """
    src = source if isinstance(source, SampleSet) else open_source(source)
    return _factor_fit(src, config, **kw)


def fit_auto(source, config: FitConfig | None = None, *, budget: int = DEFAULT_BUDGET, samples=None,
             progress: bool = True) -> FactoredBRDF:
    """``brdfactor fit --auto``: the representation of least held-out error within *budget*
    bytes (:func:`brdfactor.factor.auto.auto_fit` of ``open_source(source)``); the candidates
    and why the winner won are in ``meta["auto"]``."""
    return auto_fit(open_source(source), config, budget=budget, samples=samples, progress=progress)
