"""Hemisphere maps: inverse of forward, Jacobians integrate to 2π, the Sh convention."""
import numpy as np
import pytest

from brdfactor.directions import sample_uniform_hemisphere
from brdfactor.errors import SpecError
from brdfactor.factor.maps import MAPS, get_map
from brdfactor.testing import TOL


@pytest.mark.parametrize("name", sorted(n for n in MAPS if MAPS[n].dims == 2))
def test_inverse_of_forward(name):
    m = get_map(name)
    w = sample_uniform_hemisphere(5000, seed=4)
    st = m.forward(w)
    assert st.min() >= 0 and st.max() <= 1
    np.testing.assert_allclose(m.inverse(st), w, atol=1e-9)
    assert m.inside(st).all()


@pytest.mark.parametrize("name", sorted(n for n in MAPS if MAPS[n].dims == 1))
def test_polar_maps_keep_theta_only(name):
    """A 1-D map reads θ alone: t = ½, s increasing in θ, inverse(forward(ω)) has the same θ,
    and every azimuth at one θ lands on the same s."""
    m = get_map(name)
    w = sample_uniform_hemisphere(5000, seed=4)
    st = m.forward(w)
    assert np.all(st[:, 1] == 0.5) and st[:, 0].min() >= 0 and st[:, 0].max() <= 1
    back = m.inverse(st)
    np.testing.assert_allclose(back[:, 2], w[:, 2], atol=1e-9)
    theta = np.linspace(0, np.pi / 2, 50)
    ring = [[np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)] for t in theta for p in (0.0, 1.0, 2.5)]
    s = m.forward(np.array(ring))[:, 0].reshape(50, 3)
    assert np.all(np.diff(s[:, 0]) > 0) and np.ptp(s, axis=1).max() < 1e-12
    assert s[0, 0] == 0 and s[-1, 0] == pytest.approx(1)


def test_polar_sqrt_is_the_merl_theta_h_warp():
    """s = sqrt(θ/(π/2)): the MERL table's θh index (Matusik et al. 2003) divided by 90."""
    t = np.array([0.01, 0.2, 0.9, 1.5])
    w = np.c_[np.sin(t), np.zeros(4), np.cos(t)]
    np.testing.assert_allclose(get_map("polar_sqrt").forward(w)[:, 0], np.sqrt(t / (np.pi / 2)), rtol=1e-12)
    np.testing.assert_allclose(get_map("polar").forward(w)[:, 0], t / (np.pi / 2), rtol=1e-12)


@pytest.mark.parametrize("name,rtol", [("parabolic", 1e-3), ("concentric", 1e-9), ("orthographic", 5e-3),
                                       ("polar", 1e-5), ("polar_sqrt", 1e-3)])
def test_jacobian_integrates_to_hemisphere(name, rtol):
    """∫ |dω/(ds dt)| ds dt over the texels inside the hemisphere = 2π sr."""
    m = get_map(name)
    n = 600
    g = (np.arange(n) + 0.5) / n
    s, t = np.meshgrid(g, g)
    st = np.c_[s.ravel(), t.ravel()]
    total = (m.jacobian(st) * m.inside(st)).sum() / n ** 2
    assert total == pytest.approx(2 * np.pi, rel=rtol)


def test_jacobian_matches_finite_differences():
    for name in ("parabolic", "concentric", "polar", "polar_sqrt"):
        m = get_map(name)
        st = np.array([[0.3, 0.6], [0.7, 0.45], [0.62, 0.41]])  # away from the concentric kinks
        e = 1e-5
        ds = m.inverse(st + [e, 0]) - m.inverse(st - [e, 0])
        dt = m.inverse(st + [0, e]) - m.inverse(st - [0, e])
        area = np.linalg.norm(np.cross(ds, dt), axis=1) / (4 * e * e)
        np.testing.assert_allclose(m.jacobian(st), area, rtol=1e-5)


def test_parabolic_is_the_sh_database_map():
    """Sh: s = 1/2 + (7/16) x/(1+z), t = 1/2 + (7/16) y/(1+z)."""
    w = sample_uniform_hemisphere(100, seed=9)
    st = get_map("parabolic").forward(w)
    np.testing.assert_allclose(st[:, 0], 0.5 + 7 / 16 * w[:, 0] / (1 + w[:, 2]), atol=TOL["roundtrip"])
    np.testing.assert_allclose(st[:, 1], 0.5 + 7 / 16 * w[:, 1] / (1 + w[:, 2]), atol=TOL["roundtrip"])


def test_map_specs_and_errors():
    assert get_map("parabolic:shrink=1").shrink == 1.0
    assert get_map(get_map("concentric").spec()) == get_map("concentric")
    with pytest.raises(SpecError, match="valid choices: concentric, orthographic, parabolic"):
        get_map("spherical")
