"""``fit --auto`` on scattered measurements (factor.auto.fit_scattered): the pqpd product fitted
to the measurements plus down-weighted pairs of their interpolant, λ and the weight by K-fold CV
on the measurements, within the storage budget."""
import numpy as np

from brdfactor.base.source import SampleSet
from brdfactor.directions import sample_pairs
from brdfactor.factor import FactoredBRDF
from brdfactor.factor.auto import (PRIOR_STREAM, SCATTERED, _interpolant_options, auto_fit, fit_scattered,
                                   interpolant_prior)
from brdfactor.factor.config import FitConfig
from brdfactor.factor.cv import prior_refit
from brdfactor.factor.data import prepare
from brdfactor.factor.fit import _Builder, fit
from brdfactor.factor.system import Problem
from brdfactor.formats.scattered import ScatteredSource
from brdfactor.testing import TOL

from ._fitdata import log_smooth_texture

RES = 8


def _source(n=150):
    model = FactoredBRDF([log_smooth_texture(RES, 5), log_smooth_texture(RES, 6), log_smooth_texture(RES, 7)],
                         [2.0, 1.0, 0.5], SCATTERED["layout"], "parabolic", interpolation="log")
    wi, wo = sample_pairs(n, seed=3)
    return model, ScatteredSource(SampleSet(wi, wo, model.eval(wi, wo)), "planted-scattered")


def test_auto_on_scattered_data_is_the_weighted_fit_of_measurements_and_interpolant():
    """auto_fit dispatches to fit_scattered; its model (fit() of the weighted union of the
    measurements and the interpolant's pairs) is the one of the independent path: the scaled
    normal equations of prior_refit on all rows at the chosen (λ, w)."""
    _, src = _source()
    cfg = FitConfig(seed=0, resolution=RES, validation=0)
    fac = auto_fit(src, cfg, progress=False)
    pr = fac.meta["auto"]["prior"]
    assert pr["weight"] in pr["weights"] and fac.meta["lam"] in SCATTERED["lam_grid"]
    assert fac.layout.name == SCATTERED["layout"] == "pqpd" and fac.storage_bytes(8) <= 6204
    assert [t.shape[0] for t in fac.textures] == [RES] * 3  # config.resolution caps the budget's 26²
    # the report describes the measurements (errors on them, not on the pairs)
    assert fac.meta["samples"] == 150 and "interpolant pairs" in fac.meta["origin"]
    assert fac.meta["errors"]["fit"]["float"]["count"] == 150 * 3
    c = cfg.replace(**SCATTERED)
    problem = Problem.make(SCATTERED["layout"], "parabolic", RES)
    data = prepare(src, None, c, progress=False)
    pwi, pwo = sample_pairs(pr["pairs"], "uniform", np.random.default_rng([0, PRIOR_STREAM]))
    prior = interpolant_prior(src.samples(), data.samples.group, pwi, pwo, **_interpolant_options(src))
    ref = next(prior_refit(problem, data.samples, prior, pr["weight"], _Builder("t", "log"))(
        np.arange(len(data.samples)), [fac.meta["lam"]]))
    wi, wo = sample_pairs(2000, seed=9)
    np.testing.assert_allclose(fac.eval(wi, wo), ref.eval(wi, wo), rtol=TOL["solver_agree"])


def test_weight_zero_is_the_measurement_fit_and_validation_is_held_out():
    """With the pairs' weight 0 the fit is the plain pqpd fit of the measurements at the chosen λ;
    the reported validation is the K-fold held-out error (refits without the held-out rows)."""
    model, src = _source(400)  # 193 unknowns of the planted pqpd: enough measurements to pin them
    cfg = FitConfig(seed=0, resolution=RES, validation=1, cv=3)
    fac = fit_scattered(src, cfg, progress=False, weights=(0.0,), lam_grid=(0.01, 3.0))
    plain = fit(src, layout=SCATTERED["layout"], map="parabolic", resolution=RES, lam=fac.meta["lam"], validation=1,
                cv=3, progress=False)
    wi, wo = sample_pairs(2000, seed=9)
    np.testing.assert_allclose(fac.eval(wi, wo), plain.eval(wi, wo), rtol=TOL["solver_agree"])
    v, p = fac.meta["errors"]["validation"], plain.meta["errors"]["validation"]
    assert "3-fold held-out" in v["kind"]
    # the same folds, the same refits: the plain fit's own K-fold figure
    np.testing.assert_allclose(v["float"]["log_rmse"], p["float"]["log_rmse"], rtol=1e-9)
    # planted product, enough data: λ = 0.01 wins and the held-out error is small
    assert fac.meta["lam"] == 0.01 and v["float"]["rel_rms"] < 10 * TOL["cv_exact"]


def test_the_prior_of_a_fold_is_the_interpolant_of_its_training_rows_only():
    """The interpolant pairs of a CV refit are built from the training rows: at a training
    measurement the prior is that measurement, at a held-out one it is not."""
    _, src = _source()
    ss = src.samples()
    train, held = np.arange(0, 150, 2), np.arange(1, 150, 2)
    wi = np.vstack([ss.wi[train[:5]], ss.wi[held[:5]]])
    wo = np.vstack([ss.wo[train[:5]], ss.wo[held[:5]]])
    prior = interpolant_prior(ss, np.arange(len(ss)), wi, wo, **_interpolant_options(src))
    got = np.exp(prior(train).b)
    np.testing.assert_allclose(got[:5], ss.f[train[:5]], rtol=TOL["scattered_interp"])
    assert np.all(np.abs(got[5:] / ss.f[held[:5]] - 1) > 1e-6)


def test_the_budget_sizes_the_maps_and_a_too_small_one_is_refused():
    """At the default budget (6,204 B) the three maps are the largest that fit, 26²; a
    budget below the smallest pqpd model is a clear error naming that size."""
    import pytest

    from brdfactor.errors import InputError
    from brdfactor.factor.auto import DEFAULT_BUDGET, storage_bytes

    _, src = _source(60)
    fac = fit_scattered(src, FitConfig(seed=0, validation=0), progress=False, weights=(0.0,), lam_grid=(3.0,))
    assert [t.shape[:2] for t in fac.textures] == [(26, 26)] * 3
    assert fac.storage_bytes(8) <= DEFAULT_BUDGET < storage_bytes("pqpd", "parabolic", 27)
    with pytest.raises(InputError, match="below the smallest pqpd"):
        fit_scattered(src, FitConfig(seed=0, validation=0), progress=False, budget=100)
