"""Error metrics (the trimmed relative RMS among them) and the Laplacian."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brdfactor.directions import sample_pairs
from brdfactor.factor.metrics import TRIM_FRACTION, errors, evaluate, laplacian_energy, trimmed_rel_rms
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


# ----------------------------------------------------------------------------- trimmed relative RMS
def _trim_reference(f_hat, f, ok, fraction=TRIM_FRACTION):
    """rel_rms_trim recomputed the slow way: per-pair lists, sorted, the worst k dropped."""
    pairs = [[((a - b) / b) ** 2 for a, b, v in zip(ra, rb, rv) if v] for ra, rb, rv in zip(f_hat, f, ok)]
    pairs = sorted((p for p in pairs if p), key=lambda p: sum(p) / len(p))
    kept = pairs[:len(pairs) - int(np.floor(fraction * len(pairs) + 1e-9))]
    return float(np.sqrt(sum(sum(p) for p in kept) / sum(len(p) for p in kept)))


@pytest.mark.parametrize("channels", ["all", "one"])
def test_trimmed_rel_rms_drops_exactly_the_planted_worst_pairs(channels):
    """5,000 pairs 10 % off, the worst 0.1 % (5 pairs) 1000× off (in every channel, or in
    one): rel RMS is dominated by the 5, the trimmed figure is the rest's 0.1 exactly."""
    n, bad = 5000, [7, 900, 2500, 3333, 4999]
    f = np.random.default_rng(3).uniform(0.5, 2.0, (n, 3))
    f_hat = 1.1 * f
    f_hat[bad, :] = 1001.0 * f[bad, :] if channels == "all" else f_hat[bad, :]
    if channels == "one":
        f_hat[bad, 1] = 1001.0 * f[bad, 1]
    e = errors(f_hat, f)
    assert e["rel_rms"] > 10
    assert e["rel_rms_trim"] == pytest.approx(0.1, rel=1e-12)
    # one more outlier than the trim drops: it stays in, and shows
    f_hat[100, :] = 1001.0 * f[100, :]
    assert errors(f_hat, f)["rel_rms_trim"] > 5


def test_trimmed_rel_rms_without_outliers_is_the_full_one():
    f = np.random.default_rng(4).uniform(0.1, 3.0, (20000, 3))
    e = errors(1.1 * f, f)  # every pair equally wrong: dropping 20 changes nothing
    assert e["rel_rms_trim"] == pytest.approx(e["rel_rms"], rel=1e-12) == pytest.approx(0.1)
    g = f * (1 + 0.05 * np.random.default_rng(5).standard_normal(f.shape))
    e = errors(g, f)  # Gaussian errors: the worst 0.1 % barely matter
    assert 0.97 * e["rel_rms"] < e["rel_rms_trim"] < e["rel_rms"]
    # fewer than 1,000 pairs: nothing is dropped, trimmed is exactly the full figure
    h = f[:999].copy()
    h[0] *= 100
    e = errors(h, f[:999])
    assert e["rel_rms_trim"] == e["rel_rms"] > 1


def test_trimmed_rel_rms_counts_pairs_with_a_valid_entry():
    """Invalid entries are left out as for rel_rms; a pair with no valid entry is no pair
    (1,999 valid pairs: k = 1), and the rest agrees with the slow reference."""
    rng = np.random.default_rng(6)
    f = rng.uniform(0.5, 2.0, (2000, 3))
    f_hat = f * rng.uniform(0.8, 1.2, f.shape)
    f[0, :] = np.nan          # no valid entry: not a pair
    f[1, 0] = -1.0            # two valid entries
    f_hat[2, 2] = np.inf      # prediction not finite: entry left out
    f_hat[3, 1] = 50 * f[3, 1]  # the single worst pair
    e = errors(f_hat, f)
    ok = np.isfinite(f) & (f > 0) & np.isfinite(f_hat)
    assert e["rel_rms_trim"] == pytest.approx(_trim_reference(f_hat, f, ok), rel=1e-12)
    keep = np.ones(2000, bool)
    keep[3] = False
    assert e["rel_rms_trim"] == pytest.approx(errors(f_hat[keep], f[keep])["rel_rms"], rel=1e-12)
    assert math.isnan(errors(f_hat, f, valid=np.zeros_like(ok))["rel_rms_trim"])


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 60), fraction=st.sampled_from([1e-3, 0.02, 0.1, 0.3]), seed=st.integers(0, 2 ** 32 - 1),
       outliers=st.integers(0, 5), invalid=st.floats(0, 0.5))
def test_trimmed_rel_rms_never_exceeds_the_full_one(n, fraction, seed, outliers, invalid):
    """Property: for any errors, validity and trim fraction, trimmed ≤ full (rounding
    aside), ≥ 0, and equal to the slow reference."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(0.01, 10.0, (n, 3))
    f_hat = f * np.exp(rng.normal(0, 1, (n, 3)))
    f_hat[rng.integers(0, n, outliers), rng.integers(0, 3, outliers)] *= 1e4
    ok = rng.uniform(size=(n, 3)) >= invalid
    if not ok.any():
        ok[0, 0] = True
    full = float(np.sqrt(np.mean((((f_hat - f) / f) ** 2)[ok])))
    trim = trimmed_rel_rms(f_hat, f, ok, fraction)
    assert 0 <= trim <= full * (1 + 1e-12)
    assert trim == pytest.approx(_trim_reference(f_hat, f, ok, fraction), rel=1e-10)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(1000, 6000))
def test_errors_trimmed_never_exceeds_full(seed, n):
    """The same through errors() at the real fraction, with heavy-tailed errors."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(1e-3, 10.0, (n, 3))
    f_hat = f * (1 + rng.standard_cauchy((n, 3)) * 0.1)
    e = errors(f_hat, f)
    assert e["rel_rms_trim"] <= e["rel_rms"] * (1 + 1e-12)
    assert TRIM_FRACTION == 1e-3
