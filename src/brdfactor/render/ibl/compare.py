"""Reference images under an environment, and the figures of a comparison.

:func:`monte_carlo_image` is the ground truth of the real-time path for any BRDF source:
the Monte Carlo integral of :mod:`.montecarlo` (the *whole* environment, no key lights
taken out) plus the exact shading of extra point lights (:mod:`brdfactor.render.reference`),
on the same G-buffer. :func:`image_figures` gives the PSNR and ꟻLIP of a test image against
such a reference, and the PSNR the reference's own noise allows (its ceiling).
"""
from __future__ import annotations

import numpy as np

from ..metrics import flip, psnr
from ..reference import shade_gbuffer
from ..scene import auto_exposure, tonemap
from .montecarlo import integrate_until

#: relative pixel noise the CLI's Monte Carlo references aim at, and their most spp
DEFAULT_NOISE, DEFAULT_MAX_SPP = 0.03, 2048


def monte_carlo_image(gbuffer, camera, env, source, *, lights=(), noise: float = DEFAULT_NOISE,
                      max_spp: int = DEFAULT_MAX_SPP, seed: int = 0, progress: bool = False):
    """``(radiance (H, W, 3), IBLResult)``: *source* under *env* by Monte Carlo to the relative
    pixel noise *noise* (or *max_spp*), plus *lights* shaded exactly."""
    res = integrate_until(gbuffer, camera, env, source, target=noise, max_spp=max_spp,
                          start_spp=min(32, max_spp), seed=seed, progress=progress)
    radiance = np.array(res.radiance, dtype=np.float64)
    if lights:
        radiance += shade_gbuffer(gbuffer, camera, list(lights), source)[0]
    return radiance, res


def image_figures(reference_hdr, test_hdr, mask, *, stderr=None, exposure=None, seed: int = 0) -> dict:
    """PSNR (dB) and ꟻLIP of *test* against *reference* (linear radiance), both exposed
    alike (auto exposure of the reference unless given) and tone mapped (Reinhard);
    ``psnr_noise_ceiling``: the PSNR of the reference against itself plus one draw of
    its Monte Carlo error *stderr* (what its noise alone scores)."""
    m = np.asarray(mask, dtype=bool)
    e = auto_exposure(reference_hdr, m) if exposure is None else float(exposure)
    ref, test = tonemap(reference_hdr, e), tonemap(test_hdr, e)
    out = {"exposure": e, "psnr": psnr(ref, test, m), "flip": float(flip(ref, test, m)[0]),
           "mean_ratio": float(np.mean(np.asarray(test_hdr)[m]) / max(np.mean(np.asarray(reference_hdr)[m]), 1e-300))}
    if stderr is not None:
        rng = np.random.default_rng(seed)
        noisy = tonemap(np.asarray(reference_hdr) + rng.normal(size=np.shape(stderr)) * stderr, e)
        out["psnr_noise_ceiling"] = psnr(ref, noisy, m)
    return out
