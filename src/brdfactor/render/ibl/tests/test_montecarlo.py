"""The Monte Carlo reference of image-based lighting, as physical claims: the white
furnace, agreement of unbiased estimators (and with a quadrature), the variance
reduction of factored BRDF sampling, determinism and the noise target."""
from __future__ import annotations

import numpy as np
import pytest

import brdfactor
from brdfactor.errors import InputError
from brdfactor.factor.model import FactoredBRDF
from brdfactor.render.envmaps import get_envmap, read_envmap
from brdfactor.render.ibl import SAMPLERS, integrate_gbuffer, integrate_until
from brdfactor.testing import shared_path

from .support import TOL_IBL, sphere

ALBEDO = 0.5


@pytest.fixture(scope="module")
def scene():
    return sphere(24)


@pytest.fixture(scope="module")
def glossy_fit():
    return brdfactor.fit("ggx:alpha=0.2", resolution=16, samples=20000, validation=0, progress=False)


def _constant_factored(albedo: float) -> FactoredBRDF:
    """A factored Lambertian: unit textures, α = ρ/π (f = α·1·1·1 exactly)."""
    return FactoredBRDF([np.ones((8, 8, 3))] * 2, alpha=albedo / np.pi, interpolation="linear")


def _image_z(a, b) -> float:
    """z of the difference of two image means (channel means, pixels independent)."""
    m = a.mask & b.mask
    d = (a.radiance[m] - b.radiance[m]).mean(axis=1).sum()
    return float(d / np.sqrt((a.stderr_gray[m] ** 2 + b.stderr_gray[m] ** 2).sum()))


@pytest.mark.parametrize("sampler", sorted(SAMPLERS))
@pytest.mark.parametrize("material", ["lambert", "factored"])
def test_white_furnace_returns_the_albedo(scene, sampler, material):
    """Under radiance 1 a surface of albedo ρ reflects exactly ρ in every pixel."""
    cam, gb = scene
    src = brdfactor.open_source(f"lambert:albedo={ALBEDO}") if material == "lambert" else _constant_factored(ALBEDO)
    r = integrate_gbuffer(gb, cam, "white", src, spp=64, sampler=sampler, seed=1)
    err = np.abs(r.radiance[r.mask] - ALBEDO)
    assert r.mask.sum() > 200
    assert np.all(err <= TOL_IBL["furnace_sigma"] * r.stderr[r.mask] + TOL_IBL["furnace_exact"])
    z_mean = (r.radiance[r.mask].mean(axis=1) - ALBEDO).sum() / max(np.sqrt((r.stderr_gray[r.mask] ** 2).sum()), 1e-300)
    assert abs(z_mean) < TOL_IBL["agree_sigma"] or np.all(err <= TOL_IBL["furnace_exact"])
    if material == "lambert" and sampler in ("cosine", "brdf"):
        assert r.noise == 0.0  # f cos / p = ρ for every sample: zero variance
    print(f"furnace {material} {sampler}: max |L - ρ| {err.max():.3g}, noise {r.noise:.3g}")


def test_lambert_under_sky_matches_quadrature(scene):
    """ρ/π · E(n), with the irradiance E by quadrature over the texels, is what every
    sampler converges to: per pixel for env and MIS (well-behaved tails), for the image
    mean with cosine sampling (the sun is 10⁻³ of the cosine measure: heavy tails)."""
    cam, gb = scene
    env = get_envmap("sky")
    src = brdfactor.open_source(f"lambert:albedo={ALBEDO}")
    ref = ALBEDO / np.pi * env.irradiance(gb.normal[gb.mask].astype(np.float64))
    lo, hi = TOL_IBL["pixel_z2_band"]
    for sampler, spp in (("env", 256), ("mis", 256), ("cosine", 2048)):
        r = integrate_gbuffer(gb, cam, env, src, spp=spp, sampler=sampler, seed=2)
        v, e, g = r.radiance[gb.mask], r.stderr[gb.mask], r.stderr_gray[gb.mask]
        z_image = (v - ref).mean(axis=1).sum() / np.sqrt((g * g).sum())
        print(f"sky lambert {sampler}: image z {z_image:.2f}")
        assert abs(z_image) < TOL_IBL["agree_sigma"]
        if sampler != "cosine":
            z2 = np.mean(((v - ref) / e) ** 2)
            assert lo < z2 < hi, f"{sampler}: mean z² {z2:.3f}"


def test_mis_cosine_env_and_factored_estimates_agree_under_sky(scene, glossy_fit):
    """Five unbiased estimators of one integral (glossy factored model, sky) agree. On
    the image mean all of them; pixel by pixel the two MIS heuristics (single techniques
    have heavy tails here: env sampling misses the lobe, BRDF sampling the sun, so
    their per-pixel standard errors are unreliable; measured mean z² 3-5 and > 100)."""
    cam, gb = scene
    env = get_envmap("sky")
    runs = (("mis", 256, 3), ("mis-balance", 256, 4), ("env", 256, 3), ("cosine", 1024, 3), ("brdf", 1024, 3))
    res = {s: integrate_gbuffer(gb, cam, env, glossy_fit, spp=spp, sampler=s, seed=seed)
           for s, spp, seed in runs}
    for s in ("mis-balance", "env", "cosine", "brdf"):
        z = _image_z(res["mis"], res[s])
        print(f"sky glossy: mis vs {s}: image z {z:.2f}")
        assert abs(z) < TOL_IBL["agree_sigma"]
    a, b = res["mis"], res["mis-balance"]
    z2 = np.mean((a.radiance[a.mask] - b.radiance[a.mask]) ** 2 / (a.stderr[a.mask] ** 2 + b.stderr[a.mask] ** 2))
    lo, hi = TOL_IBL["pixel_z2_band"]
    assert lo < z2 < hi, f"power vs balance heuristic: mean z² {z2:.3f}"


def test_factored_sampling_beats_cosine_on_a_glossy_material(scene, glossy_fit):
    """At equal spp, sampling h from the factored model's own texture (Lawrence et al.
    2004) has a much lower pixel variance than cosine sampling (white environment: the
    BRDF's lobe is all of the integrand's shape)."""
    cam, gb = scene
    var = {}
    for s in ("cosine", "brdf"):
        r = integrate_gbuffer(gb, cam, "white", glossy_fit, spp=256, sampler=s, seed=4)
        var[s] = np.mean(r.stderr[r.mask] ** 2) * r.spp
    ratio = var["cosine"] / var["brdf"]
    print(f"variance ratio cosine / factored (glossy GGX 0.2 fit, white env): {ratio:.2f}")
    assert ratio > TOL_IBL["variance_ratio"]


def test_results_are_deterministic_in_the_seed(scene, glossy_fit):
    cam, gb = scene
    a = integrate_gbuffer(gb, cam, "studio", glossy_fit, spp=8, seed=7, chunk=1000)
    b = integrate_gbuffer(gb, cam, "studio", glossy_fit, spp=8, seed=7, chunk=1000, progress=True)
    c = integrate_gbuffer(gb, cam, "studio", glossy_fit, spp=8, seed=8, chunk=1000)
    assert np.array_equal(a.radiance, b.radiance) and np.array_equal(a.stderr, b.stderr)
    assert not np.array_equal(a.radiance, c.radiance)
    assert a.radiance.shape == (24, 24, 3) and np.all(a.radiance[~a.mask] == 0)
    assert a.evaluations == 16 and a.time_s > 0


def test_integrate_until_reaches_the_noise_target_under_an_hdr(glossy_fit):
    cam, gb = sphere(16)
    env = read_envmap(shared_path("envmaps", "pedestrian_overpass_1k.hdr"))
    r = integrate_until(gb, cam, env, glossy_fit, target=0.05, start_spp=16, max_spp=4096, seed=5)
    print(f"hdr: {r.spp} spp for noise {r.noise:.4f} in {r.time_s:.2f} s")
    assert r.noise <= 0.05 and 16 < r.spp < 4096
    rm = integrate_until(gb, cam, env, glossy_fit, target=0.005, metric="mean", start_spp=16, seed=5)
    assert rm.mean_rel_stderr <= 0.005 and rm.spp < r.spp  # the image mean converges much faster


def test_bad_arguments_are_refused(scene, glossy_fit):
    cam, gb = scene
    with pytest.raises(InputError):
        integrate_gbuffer(gb, cam, "white", glossy_fit, spp=1)
    with pytest.raises(brdfactor.errors.BRDFactorError):
        integrate_gbuffer(gb, cam, "white", glossy_fit, spp=4, sampler="metropolis")
    with pytest.raises(InputError):
        integrate_until(gb, cam, "white", glossy_fit, target=0.1, spp=4)
    with pytest.raises(InputError):
        integrate_gbuffer(gb, cam, "white", glossy_fit, spp=4, seed=-1)
