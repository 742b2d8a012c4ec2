"""brdfactor: homomorphic factorization of BRDFs for real-time rendering.

After McCool, Ang & Ahmad, "Homomorphic Factorization of BRDFs for
High-Performance Rendering", SIGGRAPH 2001:

.. math:: f(\\omega_i, \\omega_o) \\approx \\alpha\\, p(\\omega_i)\\, q(h)\\, p(\\omega_o)

Quick start::

    import brdfactor
    src = brdfactor.open_source("satin")          # or a MERL/RGL/CURET file
    fac = brdfactor.fit(src, resolution=32)       # FactoredBRDF (itself a source)
    f = fac.eval(wi, wo)                          # (N, 3) RGB, sr^-1
"""
from __future__ import annotations

from ._version import __version__  # noqa: E402

from .base import AnalyticModel, BRDFSource, SampleSet  # noqa: E402
from .errors import BRDFactorError, FileFormatError, InputError, SpecError  # noqa: E402
from .registry import FILE_FORMATS, MODELS, PRESETS, make_model, open_source  # noqa: E402
from .api import FactoredBRDF, FitConfig, fit, load_factored  # noqa: E402
from .formats.merl2003 import write_merl  # noqa: E402
from .formats.scattered import write_samples_npz  # noqa: E402


__all__ = ["AnalyticModel", "BRDFSource", "SampleSet", "BRDFactorError", "FileFormatError",
           "InputError", "SpecError", "open_source", "FILE_FORMATS", "MODELS", "PRESETS", "make_model",
           "fit", "FitConfig", "FactoredBRDF", "load_factored", "write_merl", "write_samples_npz", "__version__"]
