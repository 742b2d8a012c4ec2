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

__version__ = "0.2.0"

from .base import AnalyticModel, BRDFSource, SampleSet  # noqa: E402
from .errors import BRDFactorError, FileFormatError, InputError, SpecError  # noqa: E402
from .registry import formats, make_model, models, open_source  # noqa: E402


def __getattr__(name):
    # heavy parts load lazily
    if name == "fit":
        from .factor.fit import fit
        return fit
    if name == "FactoredBRDF":
        from .factor.model import FactoredBRDF
        return FactoredBRDF
    if name == "write_merl":
        from .formats.merl2003 import write_merl
        return write_merl
    if name == "write_samples_npz":
        from .formats.scattered import write_samples_npz
        return write_samples_npz
    if name == "load_factored":
        from .factor.io import load
        return load
    raise AttributeError(f"module 'brdfactor' has no attribute {name!r}")


__all__ = ["AnalyticModel", "BRDFSource", "SampleSet", "BRDFactorError", "FileFormatError",
           "InputError", "SpecError", "open_source", "formats", "models", "make_model",
           "fit", "FactoredBRDF", "load_factored", "write_merl", "write_samples_npz", "__version__"]
