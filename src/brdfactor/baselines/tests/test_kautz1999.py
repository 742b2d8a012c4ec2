"""Kautz & McCool 1999: SVD and normalized decomposition on planted and analytic BRDFs."""
import json

import numpy as np
import pytest

import brdfactor
from brdfactor.baselines import fit_kautz_mccool
from brdfactor.baselines.kautz1999 import normalized_decomposition, svd_terms
from brdfactor.baselines.matrix import build_model, sample_matrix
from brdfactor.directions import sample_pairs
from brdfactor.errors import InputError, SpecError
from brdfactor.testing import TOL, shared_path

from ._common import GlossyTest, planted, planted_observable, rel_rms


@pytest.fixture(scope="module")
def pairs():
    return sample_pairs(3000, seed=11)


@pytest.mark.parametrize("method", ["svd", "normalized"])
@pytest.mark.parametrize("map_", ["parabolic", "concentric"])
def test_planted_separable_is_recovered(pairs, method, map_):
    src = planted("wiwo", 16, map_)
    fit = fit_kautz_mccool(src, terms=1, method=method, map=map_, resolution=16)
    wi, wo = pairs
    assert rel_rms(fit.eval(wi, wo), src.eval(wi, wo)) < TOL["baseline_planted"]
    assert fit.g.min() > 0 and fit.h.min() > 0 and not fit.signed
    assert max(fit.meta["rel_residual"]) < TOL["baseline_planted"]


def test_planted_halfdiff_is_recovered_despite_invalid_pairs(pairs):
    # (h, d) texel pairs that are no upper-hemisphere (wi, wo) pair carry weight 0:
    # the SVD becomes a weighted low-rank fit (alternating least squares)
    src = planted_observable("halfdiff", 12)
    fit = fit_kautz_mccool(src, terms=1, param="halfdiff", resolution=12, invalid_pairs="mask")
    assert fit.meta["solver"] == "weighted-als" and fit.meta["invalid_pairs"] > 0
    assert fit.meta["rows_filled"] > 0  # h texels near the horizon no valid pair observes
    json.dumps(fit.info())  # plain JSON
    wi, wo = pairs
    assert rel_rms(fit.eval(wi, wo), src.eval(wi, wo)) < TOL["baseline_planted"]


def test_cosine_weighted_fit_of_planted_is_still_exact(pairs):
    src = planted("wiwo", 16)
    fit = fit_kautz_mccool(src, terms=1, resolution=16, cosine=True, solid_angle=True)
    assert fit.meta["solver"] == "svd"  # cosθi·cosθo·ΔΩ·ΔΩ is an outer product in (wi, wo)
    wi, wo = pairs
    assert rel_rms(fit.eval(wi, wo), src.eval(wi, wo)) < TOL["baseline_planted"]


def test_weighted_svd_is_optimal_in_its_own_norm():
    mat = sample_matrix(GlossyTest(), "wiwo", "parabolic", 12)
    F = mat.F[0]
    u = mat.grid_u.dirs[:, 2]
    W = np.outer(u, mat.grid_v.dirs[:, 2])  # cosθi cosθo

    def err(G, H, w):
        return np.sum(w * (F - G @ H) ** 2)
    Gw, Hw, _ = svd_terms(F, 2, W)
    Gu, Hu, _ = svd_terms(F, 2)
    assert err(Gw, Hw, W) < err(Gu, Hu, W)
    assert err(Gu, Hu, 1.0) < err(Gw, Hw, 1.0)


def test_relative_weights_lower_the_relative_error(pairs):
    src = GlossyTest()
    wi, wo = pairs
    f = src.eval(wi, wo)
    fits = {rel: fit_kautz_mccool(src, terms=1, resolution=12, relative=rel) for rel in (False, True)}
    assert fits[True].meta["solver"] == "weighted-als" and fits[True].meta["relative"]
    mat = sample_matrix(src, "wiwo", "parabolic", 12)
    u = mat.grid_u.inside.ravel()
    v = mat.grid_v.inside.ravel()

    def matrix_rel_err(m):  # on the texel-centre pairs: the fit's own objective
        G = m.g.reshape(1, -1, 3)[:, u].transpose(2, 1, 0)
        H = m.h.reshape(1, -1, 3)[:, v].transpose(2, 0, 1)
        return np.sqrt(np.mean(((G @ H - mat.F) / mat.F) ** 2))
    assert matrix_rel_err(fits[True]) < matrix_rel_err(fits[False])
    assert rel_rms(fits[True].eval(wi, wo), f) < rel_rms(fits[False].eval(wi, wo), f)


def test_svd_ignores_entries_of_weight_zero():
    mat = sample_matrix(planted("wiwo", 12), "wiwo", "parabolic", 12)
    clean = mat.F[1]
    rng = np.random.default_rng(0)
    hole = rng.random(clean.shape) < 0.1
    dirty = np.where(hole, rng.uniform(0, 50, clean.shape), clean)
    G, H, info = svd_terms(dirty, 1, (~hole).astype(float))
    assert info["solver"] == "weighted-als"
    hist = np.array(info["history"])
    assert np.all(np.diff(hist) <= 1e-12 * hist[0])  # ALS never increases the objective
    assert np.max(np.abs(G @ H - clean)) / clean.max() < TOL["baseline_planted"]
    # without the weights the outliers are fitted too
    G2, H2, _ = svd_terms(dirty, 1)
    assert np.max(np.abs(G2 @ H2 - clean)) / clean.max() > 0.1


def test_k_term_svd_error_decreases_with_k():
    src = GlossyTest()
    mat = sample_matrix(src, "wiwo", "parabolic", 32)
    wi, wo = sample_pairs(4000, seed=12)
    f = src.eval(wi, wo)
    ks = (1, 2, 4, 8)
    Gs, Hs, res = [], [], []
    for c in range(3):
        F = mat.F[c]
        G, H, _ = svd_terms(F, max(ks))
        Gs.append(G)
        Hs.append(H)
        S = np.linalg.svd(F, compute_uv=False) if c == 0 else None  # (LAPACK: one channel)
        for k in ks:
            r = np.linalg.norm(F - G[:, :k] @ H[:k])
            if S is not None:  # Eckart-Young: the residual is the norm of the dropped singular values
                np.testing.assert_allclose(r, np.sqrt(np.sum(S[k:] ** 2)), rtol=1e-8)
            res.append(r)
    assert np.all(np.diff(np.reshape(res, (3, len(ks))), axis=1) < 0)
    G, H = np.stack(Gs), np.stack(Hs)
    held = []
    for k in ks:  # on held-out pairs too (absolute RMS: the SVD's norm), at 32x32
        model = build_model(mat, G[:, :, :k], H[:, :k], {})
        held.append(np.sqrt(np.mean((model.eval(wi, wo) - f) ** 2)))
        assert model.signed == (k > 1)  # terms beyond the first are signed
    assert np.all(np.diff(held) < 0), held


def test_normalized_decomposition_formula_and_positivity():
    rng = np.random.default_rng(3)
    g, h = rng.uniform(0.5, 2, 40), rng.uniform(0.1, 1, 30)
    F = np.outer(g, h)
    G, H = normalized_decomposition(F)
    np.testing.assert_allclose(G @ H, F, rtol=1e-13)
    np.testing.assert_allclose(G[:, 0], np.sqrt(np.mean(F ** 2, axis=1)), rtol=1e-13)
    F2 = F + rng.uniform(0, 0.5, F.shape)  # not separable, positive
    G2, H2 = normalized_decomposition(F2)
    assert G2.min() > 0 and H2.min() > 0
    # the SVD's first term is the better rank-1 fit
    Gs, Hs, _ = svd_terms(F2, 1)
    assert np.linalg.norm(F2 - Gs @ Hs) <= np.linalg.norm(F2 - G2 @ H2)


def test_halfdiff_separates_a_half_vector_lobe_better(pairs):
    src = GlossyTest(f0=1.0, a=None)  # Lambert + Blinn-Phong: kd/pi + D(h), rank 1 in (h, d)
    wi, wo = pairs
    f = src.eval(wi, wo)
    e_wiwo = rel_rms(fit_kautz_mccool(src, resolution=16).eval(wi, wo), f)
    e_hd = rel_rms(fit_kautz_mccool(src, param="halfdiff", resolution=16).eval(wi, wo), f)
    assert e_hd < 0.3 * e_wiwo  # (what is left is interpolation of the n=30 lobe at 16x16)


def test_fill_keeps_multi_term_halfdiff_fits_sane(pairs):
    # with weight 0 at the invalid (h, d) texel pairs, signed terms take arbitrary values
    # there, and lookups near the validity boundary blend them in; the low-weight row
    # continuation ("fill", the default) keeps them near the data
    src = GlossyTest()
    wi, wo = pairs
    f = src.eval(wi, wo)
    err = {inv: rel_rms(fit_kautz_mccool(src, terms=2, param="halfdiff", resolution=16,
                                         invalid_pairs=inv).eval(wi, wo), f)
           for inv in ("fill", "mask")}
    one = rel_rms(fit_kautz_mccool(src, terms=1, param="halfdiff", resolution=16).eval(wi, wo), f)
    assert err["fill"] < 0.25 * one
    assert err["fill"] < err["mask"]


def test_lambert_is_rank_one():
    src = brdfactor.open_source("lambert")
    fit = fit_kautz_mccool(src, resolution=8)
    wi, wo = sample_pairs(500, seed=1)
    np.testing.assert_allclose(fit.eval(wi, wo), src.eval(wi, wo), rtol=1e-12)


def test_bad_options():
    src = planted("wiwo", 8)
    with pytest.raises(SpecError, match="valid choices: normalized, svd"):
        fit_kautz_mccool(src, method="pca", resolution=8)
    with pytest.raises(InputError, match="one term"):
        fit_kautz_mccool(src, method="normalized", terms=2, resolution=8)
    with pytest.raises(InputError, match="terms must be"):
        fit_kautz_mccool(src, terms=0, resolution=8)


def test_scattered_source_through_its_interpolant():
    """A 1-term 8x8 fit of a scattered source (CURET, through its interpolant) follows
    the measurements: it beats the best constant predictor (in log RMSE: the per-channel
    geometric mean) by a margin. (The (ωi, ωo) parameterisation does not: on CURET #1 it
    scores 0.356 against the constant's 0.376; half/difference scores 0.257.)"""
    from brdfactor.factor.metrics import errors

    path = shared_path("curet", "abrdf.dat")
    src = brdfactor.open_source(f"{path}#1")
    fit = fit_kautz_mccool(src, terms=1, resolution=8, param="halfdiff")
    wi, wo = sample_pairs(200, seed=2)
    assert np.all(np.isfinite(fit.eval(wi, wo)))
    s = src.samples()
    f, ok = s.f, s.valid
    const = np.array([np.exp(np.mean(np.log(f[ok[:, ch], ch]))) for ch in range(3)])
    e_const = errors(np.broadcast_to(const, f.shape), f, ok)["log_rmse"]
    e_fit = errors(fit.eval(s.wi, s.wo), f, ok)["log_rmse"]
    assert e_fit < TOL["beat_constant"] * e_const, (e_fit, e_const)
