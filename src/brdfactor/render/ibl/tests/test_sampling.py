"""Each sampler draws exactly the density it reports: Pearson's χ² test of its samples
against its own ``pdf`` on the sphere (Mitsuba 3's procedure, :mod:`.support`), for the
cosine, environment (built-in ``sky``, a shared ``.hdr``) and factored-BRDF samplers,
plus a negative control the test must reject."""
from __future__ import annotations

import numpy as np
import pytest

import brdfactor
from brdfactor.factor.layout import Layout
from brdfactor.factor.model import FactoredBRDF
from brdfactor.render.envmaps import get_envmap, read_envmap
from brdfactor.render.ibl import (CosineHemisphere, EnvironmentSampler, FactoredSampler, Piecewise2D,
                                  PolarDensity, brdf_sampler)
from brdfactor.testing import TOL, shared_path

from .support import PolarTestMap, chi2_test

#: χ² tests in this module (Šidák correction of the significance level)
N_TESTS = 7
#: samples per χ² test, and the trapezoid sub-grid for piecewise-constant densities: Mitsuba's
#: default of 4 points per cell misses the texel edges inside a cell (measured: p < 1e-6 for
#: a correct env sampler at ires 4, p ~ 0.2-0.4 at ires 16)
N_SAMPLES, IRES_PIECEWISE = 500_000, 16


@pytest.fixture(scope="module")
def glossy_fit():
    return brdfactor.fit("ggx:alpha=0.2", resolution=16, samples=20000, validation=0, progress=False)


def _view(theta_deg: float, n: int) -> np.ndarray:
    t = np.radians(theta_deg)
    return np.tile([np.sin(t) * np.cos(0.3), np.sin(t) * np.sin(0.3), np.cos(t)], (n, 1))


def _local(sampler, theta_deg):
    """(sample, pdf) of a local sampler at a fixed view direction."""
    return (lambda u: sampler.sample(u, _view(theta_deg, len(u))),
            lambda w: sampler.pdf(w, _view(theta_deg, len(w))))


def _assert_fits(sample, pdf, ires=IRES_PIECEWISE, seed=0):
    ok, p, msg = chi2_test(sample, pdf, n=N_SAMPLES, ires=ires, seed=seed, test_count=N_TESTS)
    print(f"chi2 p-value {p:.4g} ({msg})")
    assert ok, msg


def test_piecewise_2d_density_integrates_to_one_and_matches_weights():
    w = np.random.default_rng(3).random((5, 7)) * (np.arange(7) != 2)  # a zero column
    dist = Piecewise2D(w)
    st, p = dist.sample(np.random.default_rng(4).random((20000, 2)))
    assert np.allclose(p, dist.pdf(st))
    assert not np.any(np.floor(st[:, 0] * 7) == 2)  # never inside a zero-weight texel
    grid = (np.stack(np.meshgrid(np.arange(7), np.arange(5)), -1).reshape(-1, 2) + 0.5) / [7, 5]
    assert np.isclose(dist.pdf(grid).sum() / 35, 1.0)
    assert np.allclose(dist.pdf(grid).reshape(5, 7), 35 * w / w.sum())


def test_cosine_sampler_draws_its_density():
    c = CosineHemisphere()
    _assert_fits(lambda u: c.sample(u), c.pdf, ires=4)


def test_sky_sampler_draws_its_density():
    e = EnvironmentSampler(get_envmap("sky"))
    _assert_fits(e.sample, e.pdf)


def test_hdr_sampler_draws_its_density_rotated():
    env = read_envmap(shared_path("envmaps", "venice_sunset_1k.hdr")).rotated(30.0)
    e = EnvironmentSampler(env)
    _assert_fits(e.sample, e.pdf)


@pytest.mark.parametrize("theta_deg", [0.0, 75.0])
def test_factored_sampler_draws_its_density(glossy_fit, theta_deg):
    sampler = brdf_sampler(glossy_fit)
    assert isinstance(sampler, FactoredSampler) and sampler.shares[-1] == 0.0
    _assert_fits(*_local(sampler, theta_deg))


def _polar_model():
    s = (np.arange(32) + 0.5) / 32
    q = np.exp(-(0.5 * np.pi * s * s / 0.25) ** 2)[None, :, None].repeat(3, 2) + 0.01
    return FactoredBRDF([np.ones((8, 8, 3)), q], alpha=1.0, maps=["parabolic", PolarTestMap()]), q


def test_polar_table_sampler_draws_its_density():
    """A height-1 texture (a table over θ_h, s = sqrt(2θ/π)) is sampled with the
    Jacobian ds/dθ in its density."""
    fac, _ = _polar_model()
    sampler = FactoredSampler(fac)
    assert isinstance(sampler.densities[0], PolarDensity)
    _assert_fits(*_local(sampler, 40.0))


def test_polar_density_is_exact_at_the_pole():
    """A √θh table's density diverges like θ^(-3/2) toward the pole (uniform in s, θ = (π/2)s²),
    and h drawn there must carry it: with θ from ``arccos(h_z)`` the density was 0 below
    θ ≈ 10⁻⁷, so the rare sample that landed there weighed 10⁴ times the mean."""
    s = (np.arange(128) + 0.5) / 128
    q = np.exp(-(0.5 * np.pi * s * s / 0.005) ** 2)[None, :, None].repeat(3, 2) + 1e-3
    fac = FactoredBRDF([np.ones((8, 8, 3)), q], alpha=1.0, maps=["parabolic", "polar_sqrt"])
    sampler = FactoredSampler(fac)
    density = sampler.densities[0]
    theta = np.array([1e-10, 1e-8, 1e-6, 1e-5])  # all in the first bin (s < 1/128)
    h = np.stack([np.sin(theta), np.zeros_like(theta), np.cos(theta)], axis=1)
    p = density.pdf(h)
    np.testing.assert_allclose(p / p[-1], (theta[-1] / theta) ** 1.5, rtol=1e-3)
    wo = _view(40.0, 200_000)
    wi, pdf = sampler.sample(np.random.default_rng(3).random((wo.shape[0], 2)), wo)
    ok = pdf > 0
    w = fac.eval(wi[ok], wo[ok], check=False).mean(axis=1) * wi[ok, 2] / pdf[ok]
    print(f"f cos / pdf: max {w.max():.3g}, mean {w.mean():.3g}")
    assert w.max() <= TOL["sampler_weight_max"] * w.mean()


def test_mixture_of_h_factors_and_diffuse_part_draws_its_density(glossy_fit):
    """Two h factors on different grids (a 16x16 parabolic texture, a polar table) and a
    diffuse part ``kd``: a mixture of both h densities and cosine sampling."""
    _, q = _polar_model()
    layout = Layout("p-hq-hr", (("wi", 0), ("h", 1), ("h", 2)), ("p", "q", "r"))
    fac = FactoredBRDF([np.ones((8, 8, 3)), glossy_fit.textures[1], q], alpha=1.0, layout=layout,
                       maps=["parabolic", glossy_fit.maps[1], PolarTestMap()])
    fac.kd = np.array([0.2, 0.2, 0.2])
    sampler = FactoredSampler(fac)
    assert len(sampler.densities) == 2 and sampler.shares[-1] > 0
    _assert_fits(*_local(sampler, 60.0), seed=5)


def test_chi2_rejects_a_density_without_its_jacobian():
    """Negative control: the environment density with a wrong Jacobian (an extra
    sin θ, renormalised to total mass 1) is rejected, so the accepted tests have power."""
    e = EnvironmentSampler(get_envmap("sky", height=64))
    d, _ = e.sample(np.random.default_rng(9).random((200_000, 2)))
    norm = np.mean(np.sqrt(np.maximum(1 - d[:, 1] ** 2, 0.0)))  # E_p[sin θ] (y up)

    def wrong(w):
        return e.pdf(w) * np.sqrt(np.maximum(1 - w[:, 1] ** 2, 0.0)) / norm

    ok, p, msg = chi2_test(e.sample, wrong, n=100_000, ires=IRES_PIECEWISE)
    assert not ok and p < 1e-6, msg
