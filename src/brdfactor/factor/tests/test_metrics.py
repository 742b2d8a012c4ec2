"""Error metrics and the Laplacian."""
import numpy as np
import pytest

from brdfactor.directions import sample_pairs
from brdfactor.factor.metrics import errors, evaluate, laplacian_energy
from brdfactor.factor.smoothness import Regulariser, laplacian
from brdfactor.factor.system import Problem

from ._fitdata import planted


def test_known_errors():
    wi, wo = sample_pairs(100, seed=0)
    f = np.full((100, 3), 2.0)
    e = errors(1.1 * f, f, wi=wi, wo=wo)
    assert e["rel_rms"] == pytest.approx(0.1) and e["max_rel"] == pytest.approx(0.1)
    assert e["log_rmse"] == pytest.approx(np.log(1.1))
    assert e["cos_rmse"] == pytest.approx(0.2)
    assert errors(f, f)["rel_rms"] == 0.0


def test_invalid_entries_are_ignored():
    f = np.ones((10, 3))
    f[0, 0] = np.nan
    f[1, 1] = -1
    f_hat = np.ones((10, 3))
    f_hat[0, 0] = f_hat[1, 1] = 100.0
    e = errors(f_hat, f)
    assert e["count"] == 28 and e["rel_rms"] == 0.0
    assert errors(f_hat, f, valid=np.zeros((10, 3), bool))["count"] == 0


def test_cosine_weighting_emphasises_frontal_directions():
    wi = np.array([[0, 0, 1.0], [1, 0, 1e-3]])
    wi /= np.linalg.norm(wi, axis=1, keepdims=True)
    f = np.ones((2, 3))
    f_hat = np.array([[1.0] * 3, [2.0] * 3])   # wrong only at grazing
    assert errors(f_hat, f, wi=wi, wo=wi)["cos_rmse"] < 1e-2


def test_quantised_evaluation_is_reported():
    fac = planted(8)
    wi, wo = sample_pairs(2000, seed=1)
    e = evaluate(fac, wi, wo, fac.eval(wi, wo))
    assert e["float"]["rel_rms"] < 1e-14 and 1e-4 < e["8bit"]["rel_rms"] < 2e-2


def test_laplacian_rows_sum_to_zero_and_kill_linear_interior():
    L = laplacian(5, 7)
    np.testing.assert_allclose(L @ np.ones(35), 0, atol=1e-14)
    y, x = np.mgrid[0:5, 0:7]
    lin = (2 * x + 3 * y).ravel().astype(float)
    r = (L @ lin).reshape(5, 7)
    np.testing.assert_allclose(r[1:-1, 1:-1], 0, atol=1e-12)
    assert np.all(L.diagonal() < 0)


def test_regulariser_rows_and_normal_agree():
    prob = Problem.make("pqp", "parabolic", 5)
    reg = Regulariser(prob, 0.3, 1000.0)
    R = reg.rows()
    x = np.random.default_rng(0).standard_normal(prob.n_unknowns)
    np.testing.assert_allclose(reg.normal() @ x, R.T @ (R @ x), rtol=1e-10)
    np.testing.assert_allclose(reg.matvec(x), R.T @ (R @ x), rtol=1e-10)
    G = np.zeros((prob.n_unknowns,) * 2)
    reg.add_to_dense(G)
    np.testing.assert_allclose(G, reg.normal().toarray(), rtol=1e-10, atol=1e-12)
    assert reg.kappa == pytest.approx(1000.0 / prob.n_texels)


def test_laplacian_energy_of_constant_textures_is_zero():
    from brdfactor.factor.model import FactoredBRDF
    fac = FactoredBRDF([np.full((4, 4, 3), 0.5)] * 2, 1.0)
    assert laplacian_energy(fac) == pytest.approx(0.0, abs=1e-20)
