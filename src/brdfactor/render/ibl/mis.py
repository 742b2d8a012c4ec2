r"""Multiple importance sampling: the balance and power heuristics, and the choice of
a BRDF's sampler.

With one sample from each of two techniques (the BRDF's :math:`p_b`, the
environment's :math:`p_e`) the multi-sample MIS estimator of
:math:`\int g\,d\omega` (Veach, *Robust Monte Carlo methods for light transport
simulation*, PhD thesis, Stanford 1997, §9.2; Veach & Guibas 1995) is

.. math:: \hat I = w_b(x_b)\,\frac{g(x_b)}{p_b(x_b)} + w_e(x_e)\,\frac{g(x_e)}{p_e(x_e)},
          \qquad w_b = \frac{p_b^\beta}{p_b^\beta + p_e^\beta},\quad w_e = 1 - w_b,

unbiased for any weights with :math:`w_b + w_e = 1` wherever either density is
positive. :math:`\beta = 1` is the balance heuristic, :math:`\beta = 2` the power
heuristic (Veach's recommended default).
"""
from __future__ import annotations

import numpy as np

from ...errors import unknown_choice
from ...factor.model import FactoredBRDF
from .factored import FactoredSampler
from .sampling import CosineHemisphere

#: heuristic name -> exponent β
HEURISTICS = {"balance": 1.0, "power": 2.0}


def mis_weight(p_self, p_other, heuristic: str = "power") -> np.ndarray:
    r"""The weight :math:`p_s^\beta / (p_s^\beta + p_o^\beta)` of a sample drawn by the
    technique of density ``p_self (N,)``; 0 where both densities are 0."""
    if heuristic not in HEURISTICS:
        raise unknown_choice("MIS heuristic", heuristic, HEURISTICS)
    beta = HEURISTICS[heuristic]
    a = np.asarray(p_self, dtype=np.float64) ** beta
    b = np.asarray(p_other, dtype=np.float64) ** beta
    total = a + b
    with np.errstate(invalid="ignore"):
        w = np.divide(a, total, out=np.zeros_like(a), where=total > 0)
    # an infinite density (a pole of the map) takes the whole weight
    return np.where(np.isinf(a), 1.0, np.where(np.isinf(b), 0.0, w))


def brdf_sampler(source):
    """The BRDF sampling technique of *source*: :class:`~.factored.FactoredSampler` for a
    factored model (or a sum of such products, ``terms``) with a half-vector factor
    (Lawrence et al. 2004), otherwise
    cosine-weighted hemisphere sampling."""
    if isinstance(source, FactoredBRDF) or getattr(source, "terms", None):
        sampler = FactoredSampler(source)
        if sampler.densities:
            return sampler
    return CosineHemisphere()
