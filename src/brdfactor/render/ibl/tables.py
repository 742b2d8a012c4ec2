r"""The real-time table of a factored material under an environment: a lobe table or FIS taps.

:data:`METHODS`:

``"lobe"``
    the per-view lobe table of :mod:`.lobes` (diffuse and specular weights, one prefiltered
    lobe about one axis; 2–4 textures, one layer lookup a pixel): the default;
``"fis"``
    filtered importance sampling with the model's own half-vector densities (:mod:`.fis`;
    one small texture, :data:`~.fis.FIS_TAPS` BRDF evaluations and layer lookups a pixel);
``"auto"``
    the lobe table, unless it cannot hold the lobe: when at least :data:`SHARP_SHARE` of its
    view texels sit at its sharpest layer (within a quarter layer), the lobe is sharper than
    any prefiltered lobe the table places, and a model with an h factor gets the FIS taps.
"""
from __future__ import annotations

import numpy as np

from ...errors import unknown_choice
from .fis import FIS_TAPS, fit_fis_table
from .halfvector import half_vector_densities
from .lobefit import fit_view_table
from .prefilter import LOBE_EXPONENTS

METHODS = ("auto", "lobe", "fis")
#: the share of a lobe table's view texels at its sharpest layer above which ``"auto"`` takes FIS
SHARP_SHARE = 0.1


def sharp_share(table) -> float:
    """The share of the lobe *table*'s view texels within a quarter layer of its sharpest layer."""
    return float(np.mean(table.level >= len(LOBE_EXPONENTS) - 1.25))


def fit_env_table(material, *, taps=1, method: str = "auto", fis_taps: int = FIS_TAPS):
    """The table of *material* for real-time environment lighting by *method*
    (:data:`METHODS`): a :class:`~.lobes.ViewTable` (``taps``: 1, 4 or ``"auto"``) or a
    :class:`~.fis.FISTable` of ``fis_taps`` taps."""
    if method not in METHODS:
        raise unknown_choice("environment lighting method", method, METHODS)
    if method == "fis":
        return fit_fis_table(material, fis_taps)
    table = fit_view_table(material, taps=taps)
    if method == "auto" and sharp_share(table) >= SHARP_SHARE and half_vector_densities(material):
        return fit_fis_table(material, fis_taps)
    return table
