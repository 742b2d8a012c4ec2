"""The non-parametric factor microfacet model of baselines/bagher2016 (method npf): the
formula against an independent evaluation, reciprocity, storage, save/load, the normal
equations, planted recovery, a real material and the evaluation."""
from __future__ import annotations

import numpy as np
import pytest

from brdfactor import open_source
from brdfactor.baselines.bagher2016 import (ChannelObjective, NPFModel, fit_bagher2016, lerp_index,
                                            npf_coordinates, normalise)
from brdfactor.directions import sample_pairs
from brdfactor.errors import FileFormatError, InputError
from brdfactor.evaluation import get_method
from brdfactor.evaluation.evaluate import fit_and_evaluate
from brdfactor.testing import TOL, shared_path

from ._common import log_errors_vs_constant

#: planted recovery (exact data, default smoothness): relative RMS of the fitted model at fresh
#: pairs, relative error of kd, ks and of the table entries that the fit samples observe
#: (measured: 4.8e-6; 2.0e-4 (ks); 2.0e-4 (D), 3e-5 (F), 5e-5 (G) — the smoothness penalty's bias)
PLANTED_EVAL, PLANTED_PARAMS, PLANTED_TABLES = 1e-4, 2e-3, 2e-3
#: normal equations vs central differences (relative to the largest entry)
NORMAL_FD = 1e-6


def planted(n=(90, 90, 90), seed=0) -> NPFModel:
    """A smooth, coloured npf model in the gauge of ``normalise`` (G(0) = F(0) = 1, ∫D cos = 1)."""
    rng = np.random.default_rng(seed)
    s, u, v = (np.linspace(0.0, 1.0, k)[:, None] for k in n)
    width = np.array([0.25, 0.3, 0.35]) + 0.02 * rng.random(3)
    D = 40.0 * np.exp(-(s / width) ** 2 * 3.0) + np.array([0.02, 0.03, 0.05])
    F = 1.0 + np.array([0.6, 0.4, 0.2]) * u ** 4
    G = 1.0 / (1.0 + np.array([0.3, 0.4, 0.5]) * v ** 6)
    D, F, G, ks = normalise(D, F, G)
    return NPFModel(D, F, G, [0.05, 0.1, 0.02], ks * np.array([0.9, 0.7, 0.5]), name="planted npf")


def by_hand(model: NPFModel, wi, wo):
    """The module docstring's formula, written out independently (np.interp, arccos)."""
    out = np.zeros((len(wi), 3))
    up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    a, b = wi[up], wo[up]
    h = (a + b) / np.linalg.norm(a + b, axis=1, keepdims=True)
    th = np.arccos(np.clip(h[:, 2], -1, 1))
    td = np.arccos(np.clip(np.sum(a * h, axis=1), -1, 1))
    ti, to = np.arccos(a[:, 2]), np.arccos(b[:, 2])

    def tab(table, x):
        nodes = np.linspace(0.0, 1.0, len(table))
        return np.stack([np.interp(x, nodes, table[:, c]) for c in range(3)], axis=1)

    half = np.pi / 2
    spec = tab(model.D, np.sqrt(th / half)) * tab(model.F, td / half) * tab(model.G, ti / half) \
        * tab(model.G, to / half)
    out[up] = model.kd + model.ks * spec / (4 * a[:, 2] * b[:, 2])[:, None]
    return out


def test_evaluation_is_the_formula_and_zero_below_the_horizon():
    model = planted(n=(17, 23, 31), seed=3)
    wi, wo = sample_pairs(3000, seed=4)
    wo[:200, 2] *= -1  # below the horizon
    wo[:200] /= np.linalg.norm(wo[:200], axis=1, keepdims=True)
    f = model.eval(wi, wo)
    assert np.all(f[:200] == 0)
    assert np.allclose(f, by_hand(model, wi, wo), rtol=TOL["model_exact"], atol=0)
    assert model.isotropic and model.reciprocal


def test_reciprocal():
    model = planted(seed=1)
    wi, wo = sample_pairs(2000, seed=2)
    assert np.allclose(model.eval(wi, wo), model.eval(wo, wi), rtol=TOL["reciprocity"], atol=0)
    for q in ("log8", "float32"):
        assert np.allclose(model.eval(wi, wo, quantize=q), model.eval(wo, wi, quantize=q),
                           rtol=TOL["reciprocity"], atol=0)


def test_storage_is_counted_exactly():
    model = planted()
    assert model.texel_count == 270
    # log8: one byte per entry and channel + float32 kd, ks (6) and a log offset, span per table and channel (18)
    assert model.storage_bytes(8) == 270 * 3 + 4 * (6 + 18) == 906
    assert model.storage_bytes(32) == 270 * 3 * 4 + 4 * 6 == 3264
    small = planted(n=(10, 20, 30))
    assert small.texel_count == 60 and small.storage_bytes(8) == 60 * 3 + 96 and small.storage_bytes(32) == 744
    with pytest.raises(InputError, match="8 .*32"):
        model.storage_bytes(16)


def test_stored_tables():
    model = planted()
    wi, wo = sample_pairs(3000, seed=6)
    f = model.eval(wi, wo)
    # log8: each entry within half a code step of its value (the largest table span: D's)
    step = max(np.log(t.max(axis=0) / t.min(axis=0)).max() for t in model.tables) / 255
    q = model.eval(wi, wo, quantize="log8")
    assert np.all(np.abs(q / f - 1) <= np.expm1(4 * step / 2) + 1e-6)  # four lookups, at most ½ step each
    assert np.abs(q / f - 1).max() > 1e-4  # really quantised
    assert np.array_equal(model.eval(wi, wo, quantize=8), q)
    assert np.allclose(model.eval(wi, wo, quantize="float32"), f, rtol=1e-6, atol=0)
    with pytest.raises(InputError, match="quantize"):
        model.eval(wi, wo, quantize="srgb8")


def test_save_load_round_trip(tmp_path):
    model = planted()
    model.meta["note"] = {"x": [1, 2]}
    back = NPFModel.load(model.save(tmp_path / "npf.npz"))
    wi, wo = sample_pairs(500, seed=3)
    assert np.array_equal(back.eval(wi, wo), model.eval(wi, wo))
    assert np.array_equal(back.eval(wi, wo, quantize="log8"), model.eval(wi, wo, quantize="log8"))
    assert back.meta == model.meta and back.name == model.name
    np.savez(tmp_path / "other.npz", x=np.ones(3))
    with pytest.raises(FileFormatError):
        NPFModel.load(tmp_path / "other.npz")


def test_normal_equations_are_the_gauss_newton_system():
    n = 12
    model = planted(n=(n, n, n))
    wi, wo = sample_pairs(600, seed=8)
    f = model.eval(wi, wo)[:, 1] * np.exp(0.1 * np.sin(np.arange(600)))  # not exactly in the model
    sh, ud, ui, uo, inv = npf_coordinates(wi, wo)
    taps = tuple(lerp_index(u, n) for u in (sh, ud, ui, uo))
    ob = ChannelObjective(taps, inv, f, np.linspace(0.5, 1.5, 600), (n, n, n), 1e-3)
    x = np.r_[np.log(model.D[:, 1]) + 0.1 * np.sin(np.arange(n)), 0.05 * np.cos(np.arange(n)),
              np.log(model.G[:, 1]), np.log(0.04)]

    def res(y):
        return ob.sw * (np.log(ob.model(y)[0] + ob.eps) - ob.logf)

    jac = np.array([(res(x + e) - res(x - e)) / 2e-6 for e in np.eye(len(x)) * 1e-6]).T
    h, g = ob.normal(x)
    want_h, want_g = jac.T @ jac + ob.penalty, jac.T @ res(x) + ob.penalty @ x
    assert np.abs(h - want_h).max() <= NORMAL_FD * np.abs(want_h).max()
    assert np.abs(g - want_g).max() <= NORMAL_FD * np.abs(want_g).max()
    assert np.isclose(ob.cost(x), res(x) @ res(x) + x @ ob.penalty @ x, rtol=TOL["model_exact"])


def test_recovers_a_planted_model():
    src = planted(seed=2)
    model = fit_bagher2016(src, samples=30_000, seed=1)
    wi, wo = sample_pairs(5000, seed=11)
    f = src.eval(wi, wo)
    assert np.sqrt(np.mean((model.eval(wi, wo) / f - 1) ** 2)) < PLANTED_EVAL
    assert np.allclose(model.kd, src.kd, rtol=PLANTED_PARAMS) and np.allclose(model.ks, src.ks, rtol=PLANTED_PARAMS)
    assert model.meta["objective"]["log_rmse"] < PLANTED_EVAL
    # the entries of table intervals with at least 20 of the fit's samples on both sides
    fw, fo = sample_pairs(30_000, "uniform", np.random.default_rng([1, 1]))  # the fit's pairs (gather)
    coords = npf_coordinates(fw, fo)
    for k, (u, fitted, true) in enumerate(zip((coords[0], coords[1], coords[2]), model.tables, src.tables)):
        j, _ = lerp_index(u, len(true))
        count = np.bincount(j, minlength=len(true) - 1)
        seen = np.r_[count[0] >= 20, (count[:-1] >= 20) & (count[1:] >= 20), count[-1] >= 20]
        assert seen.sum() > 0.7 * len(true), k  # D: 73 of 90 (θh < 0.3° is rare)
        assert np.abs(fitted[seen] / true[seen] - 1).max() < PLANTED_TABLES, "DFG"[k]
    assert model.meta["params"]["bins"] == [90, 90, 90] and model.meta["data"]["origin"] == "random pairs"


def test_anisotropic_source_is_refused():
    src = open_source("ggx-aniso:alpha_x=0.08,alpha_y=0.3")
    with pytest.raises(InputError, match="isotropic BRDFs only.*anisotropic"):
        fit_bagher2016(src, samples=500)
    with pytest.raises(InputError, match="anisotropic"):
        get_method("npf").fit(src)


def test_bad_options():
    src = open_source("ggx:alpha=0.2")
    with pytest.raises(InputError, match="unknown option.*lobes"):
        fit_bagher2016(src, lobes=2)
    with pytest.raises(InputError, match="d_bins"):
        fit_bagher2016(src, d_bins=2)
    with pytest.raises(InputError, match="weights"):
        fit_bagher2016(src, weights="nope")
    with pytest.raises(InputError, match="smooth"):
        fit_bagher2016(src, smooth=-1.0)


def test_neural_brdf_beats_a_constant():
    src = open_source(str(shared_path("merl-nbrdf", "gold-paint.h5")))
    model = fit_bagher2016(src, samples=20_000, seed=0)
    e_fit, e_const = log_errors_vs_constant(model, src)
    assert e_fit < TOL["beat_constant"] * e_const, (e_fit, e_const)


def test_method_runs_through_the_evaluation(tmp_path):
    method = get_method("npf")
    assert method.family == "npf"
    src = open_source("ggx:alpha=0.15,f0=0.2/0.4/0.8,ks=0.6/0.5/0.4,kd=0.3/0.2/0.1")
    res, model = fit_and_evaluate(src, method, validation=2000, images=(), samples=8000)
    assert res["method"] == "npf" and model.meta["method"] == "npf" and res["protocol"] == "validation pairs"
    assert res["storage_bytes"] == 906 and res["texels"] == 270 and res["fit_time_s"] > 0
    assert res["validation"]["encoding"] == "log8" and res["log_rmse"] < 0.02  # GGX: nearly in the class (0.008)
    back = NPFModel.load(model.save(tmp_path / "npf.npz"))
    wi, wo = sample_pairs(200, seed=3)
    assert np.array_equal(back.eval(wi, wo), model.eval(wi, wo)) and back.meta["params"] == model.meta["params"]
