"""Image-based lighting: a CPU Monte Carlo reference of the lighting integral.

.. math:: L(x, \\omega_o) = \\int_\\Omega f(\\omega_i, \\omega_o)\\, L_{env}(\\omega_i)\\,
          \\max(n\\cdot\\omega_i, 0)\\, d\\omega_i

on a G-buffer, for any :class:`~brdfactor.base.source.BRDFSource`.

* :mod:`.distributions`: piecewise-constant 1-D and 2-D distributions (Pharr et al.).
* :mod:`.sampling`: cosine-weighted hemisphere and environment-map samplers.
* :mod:`.halfvector`, :mod:`.factored`: sampling a factored BRDF from its half-vector
  textures (Lawrence, Rusinkiewicz & Ramamoorthi 2004).
* :mod:`.mis`: the balance and power heuristics (Veach 1997), the BRDF technique.
* :mod:`.estimators`, :mod:`.result`, :mod:`.montecarlo`: the estimators, the result
  with its standard errors and noise levels, :func:`integrate_gbuffer` and
  :func:`integrate_until`.

Real-time shading under an environment (one pass, with the point lights):

* :mod:`.realtime`: :class:`EnvLighting` (:func:`prepare_environment`) and the CPU twin
  :func:`shade_environment` of the GPU's environment term.
* :mod:`.lights`: the compact bright sources as key lights (:func:`extract_key_lights`),
  and median-cut lights (Debevec 2005, the "many lights" alternative).
* :mod:`.prefilter`: the environment convolved with clamped-cosine lobes (FFT in φ).
* :mod:`.sh`: nine-coefficient irradiance (Ramamoorthi & Hanrahan 2001).
* :mod:`.lobes`, :mod:`.lobefit`: a material's lobes tabulated over the view direction,
  fitted from the factors (directional albedo, axis, spreads, layer).
* :mod:`.fis`: filtered importance sampling (Křivánek & Colbert 2008) with the model's own
  half-vector densities, for lobes no single prefiltered lobe holds (a sharp core with tails).
* :mod:`.tables`: which of the two a material gets (``auto``: by a probe environment).
* :mod:`.shading`, :mod:`.envgpu`: the WGSL of the environment term and its bind group;
  :mod:`.ggx`: the split-sum GGX baseline; :mod:`.compare`, :mod:`.study`: the Monte Carlo
  comparison and the measurements.

Measured (``python -m brdfactor.render.ibl.study``, ``brdfactor bench render``): see
:mod:`.realtime`.
"""
from __future__ import annotations

from .distributions import Piecewise1D, Piecewise2D
from .factored import FactoredSampler
from .halfvector import PolarDensity, TexelDensity
from .mis import brdf_sampler, mis_weight
from .montecarlo import SAMPLERS, integrate_gbuffer, integrate_until
from .realtime import EnvLighting, prepare_environment, shade_environment
from .result import IBLResult
from .sampling import CosineHemisphere, EnvironmentSampler

__all__ = ["Piecewise1D", "Piecewise2D", "CosineHemisphere", "EnvironmentSampler", "FactoredSampler",
           "TexelDensity", "PolarDensity", "brdf_sampler", "mis_weight", "SAMPLERS", "integrate_gbuffer",
           "integrate_until", "IBLResult", "EnvLighting", "prepare_environment", "shade_environment"]
