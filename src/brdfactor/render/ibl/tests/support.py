"""Shared support of the IBL tests: the tolerances (one place), scenes, test-only
hemisphere maps, and Pearson's χ² test of a sampler against its own density.

The χ² test is Mitsuba 3's (``mitsuba.chi2.ChiSquareTest`` with ``SphericalDomain``):
its histogram and trapezoid-rule tabulation of the density are repeated here on numpy
arrays, and Mitsuba's own ``math_py.chi2`` (pooling of cells with expected count below
5, the statistic and degrees of freedom) and ``math_py.rlgamma`` (the p-value) finish
it. The harness class itself cannot drive a numpy sampler in this venv: its
``scalar_rgb`` variant lacks the vectorised types it needs
(``ScalarBoundingBox2f``, ``dr.arange``), and the ``llvm_ad_rgb`` variant aborts the
interpreter in LLVM's code generator (``Cannot select: fmaximum``).
"""
from __future__ import annotations

import numpy as np

from brdfactor.factor.maps.base import HemisphereMap
from brdfactor.factor.model import FactoredBRDF
from brdfactor.render.reference import raytrace_sphere_gbuffer
from brdfactor.render.scene import Camera
from brdfactor.testing import unavailable

#: every tolerance of the IBL tests
TOL_IBL = {
    "chi2_significance": 0.01,  # χ² test level, Šidák-corrected over the tests of a module
    "furnace_sigma": 5.0,       # |L - ρ| <= this x stderr per pixel (white furnace)
    "furnace_exact": 1e-12,     # cosine sampling of a Lambertian: zero-variance estimator
    "agree_sigma": 4.5,         # two unbiased estimates of an image mean: |a - b| <= this x σ_diff
    "pixel_z2_band": (0.7, 1.4),  # mean z² per pixel of two estimators with well-behaved tails
    "variance_ratio": 3.0,      # cosine / factored mean pixel variance at equal spp (glossy, white env)
    "sharp_layer_rel": 0.1,     # a 512-row n = 2^12 layer against its closed form for a 0.5° disc
}

#: Mitsuba's χ² defaults: vertical resolution (cells in cos θ; φ gets half) and sub-grid per cell
CHI2_RES, CHI2_IRES = 101, 4


def sphere(size: int = 24):
    """A camera and the exact G-buffer of the unit sphere it sees (``size`` x ``size``)."""
    cam = Camera(width=size, height=size)
    return cam, raytrace_sphere_gbuffer(cam)


class PolarTestMap(HemisphereMap):
    """A 1-D map over θ for height-1 textures (test only): ``s = sqrt(2θ/π)``, so
    ``θ = (π/2) s²`` is not linear and the Jacobian ``ds/dθ`` matters."""

    map_name = "polar-test"
    default_shrink = 1.0

    def _to_square(self, w):
        theta = np.arccos(np.clip(w[:, 2], -1.0, 1.0))
        s = np.sqrt(np.clip(2.0 * theta / np.pi, 0.0, 1.0))
        return np.stack([2.0 * s - 1.0, np.zeros_like(s)], axis=1)

    def _from_square(self, ab):
        s = np.clip((ab[:, 0] + 1.0) / 2.0, 0.0, 1.0)
        theta = 0.5 * np.pi * s * s
        return np.stack([np.sin(theta), np.zeros_like(s), np.cos(theta)], axis=1)

    def _square_jacobian(self, ab):
        return np.ones(ab.shape[0])


def _mitsuba_math():
    try:
        import mitsuba as mi
    except ImportError:
        unavailable("mitsuba is not installed (its chi2 pooling and p-value are used)")
    mi.set_variant("scalar_rgb")
    from mitsuba.python import math_py
    return math_py


def _to_domain(d: np.ndarray) -> np.ndarray:
    """SphericalDomain.map_backward: direction -> (φ, -cos θ) in [-π, π] x [-1, 1]."""
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    return np.stack([np.arctan2(d[:, 1], d[:, 0]), -d[:, 2]], axis=1)


def _from_domain(p: np.ndarray) -> np.ndarray:
    """SphericalDomain.map_forward: (φ, -cos θ) -> direction."""
    cos_t = -p[:, 1]
    sin_t = np.sqrt(np.maximum(1.0 - cos_t * cos_t, 0.0))
    return np.stack([np.cos(p[:, 0]) * sin_t, np.sin(p[:, 0]) * sin_t, cos_t], axis=1)


def chi2_test(sample, pdf, *, n: int = 400_000, res: int = CHI2_RES, ires: int = CHI2_IRES,
              seed: int = 0, test_count: int = 1) -> tuple:
    """χ² goodness of fit of ``sample(u (n, 2)) -> (directions, pdf)`` against
    ``pdf(directions)`` on the sphere; failed samples (pdf 0) carry weight 0.

    Returns ``(accepted, p_value, messages)``, as Mitsuba's ``ChiSquareTest.run``.
    """
    math_py = _mitsuba_math()
    rx, ry = int(res / 2), int(res)
    lo, ext = np.array([-np.pi, -1.0]), np.array([2 * np.pi, 2.0])
    u = np.random.default_rng(seed).random((n, 2))
    dirs, p = sample(u)
    weight = (np.asarray(p) > 0).astype(np.float64)
    xy = (_to_domain(np.asarray(dirs, dtype=np.float64)) - lo) / ext
    cell = np.clip((xy * [rx, ry]).astype(np.int64), 0, [rx - 1, ry - 1])
    hist = np.bincount(cell[:, 0] + cell[:, 1] * rx, weights=weight, minlength=rx * ry)
    # trapezoid rule over ires x ires points per cell, as ChiSquareTest.tabulate_pdf
    size = ext / [rx, ry]
    spacing = size / (ires - 1)
    k = np.arange(ires)
    tw = np.where((k == 0) | (k == ires - 1), 0.5, 1.0)
    cy, cx, sy, sx = np.meshgrid(np.arange(ry), np.arange(rx), k, k, indexing="ij")
    pts = lo + np.stack([cx, cy], -1) * size + (np.stack([sx, sy], -1) + 1e-4) * (1 - 2e-4) * spacing
    w = tw[sy] * tw[sx] * np.prod(spacing) * n
    dens = np.asarray(pdf(_from_domain(pts.reshape(-1, 2))), dtype=np.float64).reshape(w.shape)
    expected = (dens * w).sum(axis=(2, 3)).ravel()     # cell index = x + y * rx
    msgs = [f"histogram sum {hist.sum() / n:.6f}, pdf sum {expected.sum() / n:.6f}"]
    order = np.argsort(expected, kind="stable")
    chi2, dof, pooled_in, pooled_out = math_py.chi2(hist[order], expected[order], 5)
    fail = dof < 1 or bool(np.any((expected == 0) & (hist != 0))) or expected.sum() / n > 1.1
    p_value = float(1.0 - math_py.rlgamma(dof / 2, chi2 / 2))
    level = 1.0 - (1.0 - TOL_IBL["chi2_significance"]) ** (1.0 / test_count)
    msgs.append(f"chi2 {chi2:.1f}, dof {dof}, pooled {pooled_in} -> {pooled_out}, p {p_value:.4g}")
    return (not fail) and p_value >= level and np.isfinite(p_value), p_value, "; ".join(msgs)


def heavy_tailed_model(floor: float = 1e-4):
    """p(θ)·q(θh)·p(θ), q ∝ (1 + (θh/0.005)²)⁻² + *floor* on a √θh map: a 0.3° core with tails
    out to tens of degrees, as the 1-D fits of metals have; sharper than any lobe-table layer
    (with the default floor most of q's energy is in the tails; with 10⁻⁶, in the core)."""
    s = (np.arange(128) + 0.5) / 128
    q = (1.0 / (1.0 + (0.5 * np.pi * s * s / 0.005) ** 2) ** 2 + floor)[None, :, None].repeat(3, 2)
    return FactoredBRDF([np.ones((1, 16, 3)), q], [0.9, 0.8, 0.7], "pqp", ["polar", "polar_sqrt"],
                        interpolation="log")
