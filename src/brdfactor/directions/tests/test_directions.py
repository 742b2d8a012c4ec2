"""Direction conversions: Rusinkiewicz round trips and invariants (property tests)."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from brdfactor.directions import (difference_vector, directional_albedo, from_rusinkiewicz,
                                  from_spherical, half_vector, merl_grid, sample_cosine_hemisphere,
                                  sample_pairs, sample_stratified_hemisphere,
                                  sample_uniform_hemisphere, to_rusinkiewicz, to_spherical)
from brdfactor.directions.sampling import half_pair_density, sample_half_pairs, sample_mixed_pairs
from brdfactor.testing import TOL

angle = st.floats(0.01, np.pi / 2 - 0.01)
azimuth = st.floats(-np.pi + 1e-3, np.pi - 1e-3)


@settings(max_examples=200, deadline=None)
@given(angle, azimuth, angle, azimuth)
def test_rusinkiewicz_round_trip(ti, pi, to, po):
    wi = from_spherical(np.array([ti]), np.array([pi]))
    wo = from_spherical(np.array([to]), np.array([po]))
    th, ph, td, pd = to_rusinkiewicz(wi, wo)
    wi2, wo2 = from_rusinkiewicz(th, ph, td, pd)
    np.testing.assert_allclose(wi2, wi, atol=TOL["direction"])
    np.testing.assert_allclose(wo2, wo, atol=TOL["direction"])
    # the half vector has angles (th, ph); d.z = wi . h
    h = half_vector(wi, wo)
    np.testing.assert_allclose(np.cos(th), h[:, 2], atol=TOL["direction"])
    np.testing.assert_allclose(np.cos(td), np.sum(wi * h, axis=1), atol=TOL["direction"])


@settings(max_examples=100, deadline=None)
@given(angle, azimuth, angle, azimuth)
def test_difference_vector_swap_reflects(ti, pi, to, po):
    """d(wo, wi) = (-dx, -dy, dz): swapping the directions reflects d through its pole."""
    wi = from_spherical(np.array([ti]), np.array([pi]))
    wo = from_spherical(np.array([to]), np.array([po]))
    d1 = difference_vector(wi, wo)
    d2 = difference_vector(wo, wi)
    np.testing.assert_allclose(d2, d1 * [-1, -1, 1], atol=TOL["direction"])
    np.testing.assert_allclose(np.linalg.norm(d1, axis=1), 1.0, atol=TOL["direction"])


def test_spherical_round_trip():
    w = sample_uniform_hemisphere(1000, seed=1)
    t, p = to_spherical(w)
    np.testing.assert_allclose(from_spherical(t, p), w, atol=TOL["direction"])


def test_samplers_are_unit_upper_and_seeded():
    for s in (sample_uniform_hemisphere(5000, 3), sample_cosine_hemisphere(5000, 3),
              sample_stratified_hemisphere(20, 40, 3)):
        np.testing.assert_allclose(np.linalg.norm(s, axis=1), 1.0, atol=1e-12)
        assert (s[:, 2] >= 0).all()
    a = sample_pairs(100, "uniform", seed=7)
    b = sample_pairs(100, "uniform", seed=7)
    assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()


def test_sampler_distributions():
    """Uniform: E[cosθ] = 1/2; cosine-weighted: E[cosθ] = 2/3."""
    u = sample_uniform_hemisphere(200_000, 0)
    c = sample_cosine_hemisphere(200_000, 0)
    assert abs(u[:, 2].mean() - 0.5) < 5e-3
    assert abs(c[:, 2].mean() - 2 / 3) < 5e-3


def test_merl_grid_layout():
    wi, wo, th, td, pd = merl_grid()
    assert wi.shape == (1_458_000, 3)
    # index = pd + 180*td + 180*90*th: the fastest axis is phi_d
    assert pd[1] > pd[0] and th[1] == th[0] and td[180] > td[0] and th[180 * 90] > th[0]
    th2, ph2, td2, pd2 = to_rusinkiewicz(wi[::997], wo[::997])
    np.testing.assert_allclose(th2, th[::997], atol=1e-9)
    np.testing.assert_allclose(td2, td[::997], atol=1e-9)
    np.testing.assert_allclose(np.mod(pd2, 2 * np.pi), pd[::997], atol=1e-9)


def test_albedo_of_lambert_is_its_albedo():
    from brdfactor import open_source

    src = open_source("lambert:albedo=0.7/0.5/0.2")
    rho = directional_albedo(src, sample_uniform_hemisphere(5, 2))
    np.testing.assert_allclose(rho, np.tile([0.7, 0.5, 0.2], (5, 1)), rtol=TOL["albedo_quad"])


def test_mixed_pairs_sample_the_specular_peak_and_their_weights_are_the_uniform_measure():
    """sample_mixed_pairs (half of them about the specular direction): every pair above the
    horizon and seeded; a sixth of them within
    θh < 5° (uniform pairs: 0.4 %); weighted by p_uniform / p_mixture they estimate the same
    integrals as uniform pairs (so their density is right), and the half-vector density
    integrates to 1 over its own samples (E_half[p_uniform / p_half] = 1)."""
    wi, wo, w = sample_mixed_pairs(400_000, 1, share=0.5)
    assert (wi[:, 2] > 0).all() and (wo[:, 2] > 0).all()
    again = sample_mixed_pairs(1000, 1)
    assert again[0].tobytes() == sample_mixed_pairs(1000, 1)[0].tobytes()
    ui, uo = sample_pairs(400_000, "uniform", seed=2)

    def near(a, b):
        return np.mean(np.arccos(np.clip(half_vector(a, b)[:, 2], -1, 1)) < np.radians(5))

    assert near(wi, wo) > 0.15 and near(wi, wo) > 20 * near(ui, uo)
    for g in (lambda a, b: a[:, 2] * b[:, 2], lambda a, b: (a[:, 0] + b[:, 0]) ** 2,
              lambda a, b: np.ones(len(a)), lambda a, b: np.exp(4 * half_vector(a, b)[:, 2])):
        assert np.mean(w * g(wi, wo)) == pytest.approx(np.mean(g(ui, uo)), rel=TOL["mc_mean"] * 2)
    hi, ho, accept = sample_half_pairs(400_000, 5)
    assert 0.5 < accept < 0.8
    p_u = 1 / (2 * np.pi) ** 2
    assert np.mean(p_u / half_pair_density(hi, ho, accept)) == pytest.approx(1.0, rel=TOL["mc_mean"])
