"""K-fold cross-validation with a refit function (factor.cv.cross_validate(refit=...)): the
nonlinear fit (kd, sums of products) inside the CV of scattered data, the measurements plus a
prior's pairs, and that no refit ever sees its held-out rows."""
import numpy as np

from brdfactor.base.source import SampleSet
from brdfactor.directions import sample_pairs
from brdfactor.factor import FactoredBRDF
from brdfactor.factor.config import FitConfig
from brdfactor.factor.cv import (cross_validate, folds, prior_refit, scale_equations, select_prior)
from brdfactor.factor.data import prepare
from brdfactor.factor.fit import _Builder, fit
from brdfactor.factor.system import Problem, Samples, normal_equations
from brdfactor.testing import TOL

from ._fitdata import log_smooth_texture


def _scattered(model, n=300, seed=1):
    """*n* scattered 'measurements' of *model* (a bare SampleSet: scattered, K-fold validated)."""
    wi, wo = sample_pairs(n, seed=seed)
    return SampleSet(wi, wo, model.eval(wi, wo))


def _planted_kd(res=6):
    texs = [log_smooth_texture(res, 3, amp=1.5), log_smooth_texture(res, 4, amp=1.5)]
    return FactoredBRDF(texs, [30.0, 20.0, 15.0], "pqp", "parabolic", kd=(1.0, 0.8, 0.9), interpolation="log")


def _product_data(res=6, n=300):
    model = FactoredBRDF([log_smooth_texture(res, 1), log_smooth_texture(res, 2)], [2.0, 1.0, 0.5], "hd",
                         "parabolic", interpolation="log")
    ss = _scattered(model, n)
    cfg = FitConfig(layout="hd", map="parabolic", resolution=res, rotate=False)
    return model, ss, cfg, Problem.make("hd", "parabolic", res), prepare_(ss, cfg)


def prepare_(ss, cfg):
    from brdfactor.factor.data import SampleSource

    return prepare(SampleSource(ss), None, cfg, progress=False)


def test_scale_equations_is_the_system_of_scaled_weights():
    """Scaling accumulated normal equations == accumulating the rows with scaled weights."""
    _, _, _, problem, data = _product_data()
    s = data.samples
    a = scale_equations(normal_equations(problem, s), 0.37)
    b = normal_equations(problem, Samples(s.wi, s.wo, s.b, 0.37 * s.c, s.group))
    np.testing.assert_allclose(a.G, b.G, rtol=1e-12, atol=1e-12 * np.abs(b.G).max())
    np.testing.assert_allclose(a.r, b.r, rtol=1e-12, atol=1e-12 * np.abs(b.r).max())
    np.testing.assert_allclose(a.weight, b.weight, rtol=1e-12)


def test_prior_refit_at_weight_zero_is_the_plain_cv():
    """Two code paths of the same K-fold CV: the default linear refit and prior_refit(w = 0)."""
    _, _, cfg, problem, data = _product_data()
    build = _Builder("t", "log")
    lams = [1e-3, 0.1]
    a = cross_validate(problem, data.samples, lams, 3, 0, build)
    b = cross_validate(problem, data.samples, lams, 3, 0, build,
                       refit=prior_refit(problem, data.samples, lambda rows: 1 / 0, 0.0, build))
    np.testing.assert_allclose(a["log_rmse"], b["log_rmse"], rtol=1e-9)
    # a planted product in the model class is recovered on held-out rows
    assert a["rel_rms"][0] < TOL["cv_exact"] * 10


def test_refits_never_see_their_held_out_rows():
    """Every refit (and the prior built for it) gets only training rows, and corrupting the
    held-out values of a fold does not change that fold's predictions."""
    _, _, cfg, problem, data = _product_data()
    build = _Builder("t", "log")
    seen = []
    s = data.samples

    def prior(rows):  # the 'interpolant' of the training rows: here just their own values
        seen.append(np.asarray(rows).copy())
        return s.subset(rows)

    rep = cross_validate(problem, s, [0.01], 3, 0, build, refit=prior_refit(problem, s, prior, 0.5, build))
    test_folds = folds(s, 3, 0)
    assert len(seen) == 3
    for rows, test in zip(seen, test_folds):
        assert np.intersect1d(rows, test).size == 0 and rows.size + test.size == len(s)
    # corrupt fold 0's held-out values: the other folds' refits change, fold 0's predictions do not
    bad = Samples(s.wi, s.wo, s.b.copy(), s.c, s.group)
    bad.b[test_folds[0]] += 3.0
    refit_good = prior_refit(problem, s, prior, 0.5, build)
    refit_bad = prior_refit(problem, bad, lambda rows: bad.subset(rows), 0.5, build)
    train0 = np.setdiff1d(np.arange(len(s)), test_folds[0])
    te = s.subset(test_folds[0])
    p_good = next(refit_good(train0, [0.01])).eval(te.wi, te.wo)
    p_bad = next(refit_bad(train0, [0.01])).eval(te.wi, te.wo)
    np.testing.assert_allclose(p_good, p_bad, rtol=1e-12)
    assert np.isfinite(rep["log_rmse"][0])


def test_select_prior_takes_a_true_prior_and_refuses_a_wrong_one():
    """CV on the measurements chooses the prior's weight: pairs of the true BRDF lower the
    held-out error of few measurements (w > 0), pairs of a wrong one (the truth x 3) do not."""
    model, ss, cfg, problem, _ = _product_data(res=8, n=60)
    data = prepare_(ss, cfg)
    build = _Builder("t", "log")
    pwi, pwo = sample_pairs(2000, seed=7)

    def prior_of(scale):
        f = model.eval(pwi, pwo) * scale
        return lambda rows: Samples(pwi, pwo, np.log(f), np.ones_like(f), None)

    lam_true, w_true, rep_true = select_prior(problem, data.samples, prior_of(1.0), [0.1], [0.0, 1.0], 3, 0,
                                              build)
    lam_bad, w_bad, rep_bad = select_prior(problem, data.samples, prior_of(3.0), [0.1], [0.0, 1.0], 3, 0, build)
    assert w_true == 1.0 and rep_true["log_rmse"][1][0] < 0.5 * rep_true["log_rmse"][0][0]
    assert w_bad == 0.0 and rep_bad["best"] == [0, 0]


def test_kd_on_scattered_data_is_cross_validated_by_its_own_refits():
    """kd + a product on a scattered set: no longer refused; its K-fold held-out error comes from
    the nonlinear refits (fit.sum_refit inside cross_validate) and recovers a planted kd + product
    on held-out rows (better than the product alone); lam='auto' chooses λ by those refits."""
    model = _planted_kd()
    ss = _scattered(model, n=400)
    base = dict(layout="pqp", map="parabolic", resolution=6, rotate=False, steps=20, progress=False)
    kd = fit(ss, kd=True, lam=1e-3, validation=1, cv=3, **base)
    plain = fit(ss, kd=False, lam=1e-3, validation=1, cv=3, **base)
    e_kd = kd.meta["errors"]["validation"]
    e_plain = plain.meta["errors"]["validation"]
    assert "3-fold" in e_kd["kind"]
    assert e_kd["float"]["log_rmse"] < TOL["planted_sum"] * 4
    assert e_kd["float"]["log_rmse"] < e_plain["float"]["log_rmse"]
    assert np.any(kd.kd > 0)  # the sum was kept (kd trades against a flat part of p, q: not identifiable alone)
    auto = fit(ss, kd=True, lam="auto", lam_grid=(1e-3, 10.0), cv=3, validation=0, **base)
    assert auto.meta["lam"] == 1e-3 and auto.meta["cv"]["best"] == 0
