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

import importlib
import importlib.util

from ._version import __version__  # noqa: E402

from .errors import BRDFactorError, FileFormatError, InputError, SpecError  # noqa: E402

#: the rest of the API, loaded on first use (PEP 562): ``import brdfactor`` (and so every
#: ``brdfactor`` command, whose modules live in this package) imports neither numpy nor
#: scipy nor the fit; ``brdfactor --help`` starts in a few hundredths of a second
_LAZY = {
    "AnalyticModel": "brdfactor.base", "BRDFSource": "brdfactor.base", "SampleSet": "brdfactor.base",
    "FILE_FORMATS": "brdfactor.registry", "MODELS": "brdfactor.registry", "PRESETS": "brdfactor.registry",
    "make_model": "brdfactor.registry", "open_source": "brdfactor.registry",
    "fit": "brdfactor.api", "fit_auto": "brdfactor.api", "load_factored": "brdfactor.api", "FitConfig": "brdfactor.factor.config",
    "FactoredBRDF": "brdfactor.factor.model", "write_merl": "brdfactor.formats.merl2003",
    "write_samples_npz": "brdfactor.formats.scattered",
}


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if not name.startswith("__") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")  # a submodule: brdfactor.registry, ...
    raise AttributeError(f"module 'brdfactor' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["AnalyticModel", "BRDFSource", "SampleSet", "BRDFactorError", "FileFormatError",
           "InputError", "SpecError", "open_source", "FILE_FORMATS", "MODELS", "PRESETS", "make_model",
           "fit", "fit_auto", "FitConfig", "FactoredBRDF", "load_factored", "write_merl", "write_samples_npz", "__version__"]
