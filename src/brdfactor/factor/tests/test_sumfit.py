"""kd + sums of products (factor.sumfit): planted recovery, the Gauss–Newton gradient, and
never worse than the product alone."""
import numpy as np
import pytest

from brdfactor import open_source
from brdfactor.base.source import SampleSet
from brdfactor.directions import sample_pairs
from brdfactor.errors import InputError
from brdfactor.factor import FactoredBRDF
from brdfactor.factor.fit import fit, solve_terms
from brdfactor.factor.config import FitConfig
from brdfactor.factor.data import prepare
from brdfactor.factor.fit import _regulariser
from brdfactor.factor.sumfit import _normal_equations, _objective, _Taps
from brdfactor.factor.system import Problem
from brdfactor.factor.texture import LOG8_FLOOR, LOG8_MAX_SPAN
from brdfactor.testing import TOL

MAPS = ["polar", "polar_sqrt", "polar"]


def _row(n, seed, lo=0.3):
    x = np.linspace(0, 1, n)[None, :, None]
    rng = np.random.default_rng(seed)
    return lo + (1 - lo) * (0.5 + 0.5 * np.cos(rng.uniform(1, 3, 3) * x + rng.uniform(0, 3, 3)))


def planted(kd=(0.02, 0.05, 0.01)):
    """kd + a broad polar product + a sharp one (q2 peaked at θh = 0)."""
    sharp = np.exp(-np.linspace(0, 1, 24) ** 2 * 40)[None, :, None] * np.ones(3) + 1e-3
    texs = [_row(24, 1), _row(24, 2), _row(24, 3), _row(24, 4), sharp, _row(24, 5)]
    return FactoredBRDF(texs, [[0.5, 0.4, 0.3], [3.0, 2.0, 4.0]], "pqpd+pqpd", MAPS * 2, kd=kd,
                        interpolation="log", name="planted-sum")


def _fit_planted(model, **kw):
    wi, wo = sample_pairs(30000, seed=1)
    ss = SampleSet(wi, wo, model.eval(wi, wo))
    opts = dict(layout="pqpd+pqpd", map=MAPS * 2, resolution=24, lam=1e-6, kd=True, steps=40,
                validation=0, rotate=False, isotropic_approx=True)  # a bare sample set: isotropy unknown
    opts.update(kw)
    return fit(ss, progress=False, **opts), (wi, wo)


def test_a_planted_kd_plus_two_products_is_recovered():
    model = planted()
    fac, _ = _fit_planted(model)
    wi, wo = sample_pairs(5000, seed=2)
    err = np.log(fac.eval(wi, wo)) - np.log(model.eval(wi, wo))
    assert np.sqrt(np.mean(err ** 2)) < TOL["planted_sum"]
    # kd trades against a flat part of the broad term (not identifiable alone), but it is there and
    # below every value of the BRDF
    assert np.all(fac.kd > 0.5 * model.kd) and np.all(fac.kd <= model.eval(wi, wo).min(axis=0))
    # the product alone cannot do it: the claim needs both terms and kd
    one, _ = _fit_planted(model, layout="pqpd", map=MAPS, kd=False)
    err1 = np.log(one.eval(wi, wo)) - np.log(model.eval(wi, wo))
    assert np.sqrt(np.mean(err1 ** 2)) > 5 * TOL["planted_sum"]


def test_gradient_of_the_normal_equations_is_that_of_the_objective():
    """J^T C r + R^T R x == ½ dE/dx by central differences (each term's texels, log α, kd)."""
    model = planted()
    cfg = FitConfig(layout="pqpd+pqpd", map=MAPS * 2, resolution=8, lam=1e-2, kd=True, validation=0, rotate=False,
                    samples=400)
    data = prepare(model, None, cfg, progress=False)
    problem = Problem.make(cfg.layout, cfg.map, cfg.resolution)
    terms = problem.terms()
    regs = [_regulariser(data)(p, cfg.lam) for p in terms]
    tp = _Taps(terms, data.samples.wi, data.samples.wo)
    rng = np.random.default_rng(3)
    x = rng.normal(0, 0.3, tp.n)
    x[tp.kd_col] = 0.0
    kd, b, c = 0.03, data.samples.b[:, 0], data.samples.c[:, 0]
    _, grad = _normal_equations(tp, tp.split(x), kd, b, c, regs)
    num = np.zeros(tp.n)
    e = 1e-6
    for j in range(tp.n):
        xp, xm = x.copy(), x.copy()
        if j == tp.kd_col:
            num[j] = (_objective(tp, tp.split(x), kd + e, b, c, regs) - _objective(tp, tp.split(x), kd - e, b, c, regs)) / (4 * e)
            continue
        xp[j] += e
        xm[j] -= e
        num[j] = (_objective(tp, tp.split(xp), kd, b, c, regs) - _objective(tp, tp.split(xm), kd, b, c, regs)) / (4 * e)
    assert np.max(np.abs(grad - num)) <= TOL["lm_gradient"] * np.max(np.abs(num)) * 1e3


def test_kd_is_never_worse_on_the_fit_objective_than_the_product_alone():
    """On a pure product (kd = 0 is the truth) the kd fit keeps the product's objective or better."""
    src = open_source("ggx:alpha=0.3")
    opts = dict(layout="pqpd", map=MAPS, resolution=32, lam=0.01, samples=20000, validation=0, progress=False)
    plain = fit(src, **opts)
    with_kd = fit(src, kd=True, **opts)
    wi, wo = sample_pairs(20000, seed=1)  # the fit samples (seed 0 draws with [0, 1]; any fixed set is fine)
    f = src.eval(wi, wo)

    def e(m):
        return float(np.sqrt(np.mean((np.log(m.eval(wi, wo)) - np.log(f)) ** 2)))

    assert e(with_kd) <= e(plain) * 1.02
    info = with_kd.report.solve["info"]
    assert "levenberg_marquardt" in info and set(info) >= {"kd_start", "fell_back_to_product"}


def test_polar_maps_refuse_an_anisotropic_source_unless_asked():
    src = open_source("ggx-aniso")
    with pytest.raises(InputError, match="anisotropic.*polar.*isotropic_approx"):
        fit(src, layout="pqpd", map=MAPS, resolution=16, samples=2000, validation=0, progress=False)
    fac = fit(src, layout="pqpd", map=MAPS, resolution=16, samples=2000, validation=0, progress=False,
              isotropic_approx=True)
    assert fac.isotropic


def test_sum_options_are_validated():
    with pytest.raises(Exception, match="refine"):
        FitConfig(layout="pqp+pqp", refine=2, interpolation="linear")
    with pytest.raises(InputError, match="steps"):
        FitConfig(kd=True, steps=0)
    assert callable(solve_terms)


def test_a_sum_fit_stays_within_what_its_8bit_storage_holds():
    """Started from a model whose sharp term's factor spans e^60 (beyond log8's e^27.6 per
    channel), the fit ends inside what the storage holds: every texture channel within
    LOG8_MAX_SPAN, and the 8-bit model within quantisation of the float one. (Unprojected,
    such floored texels under a large α made an RGL malachite fit's 8-bit log RMSE 5.0,
    against 0.63 unquantised.)"""
    x = np.linspace(0, 1, 24)[None, :, None]
    steep = np.exp(-60 * x) * np.ones(3)  # q2 of the sharp term: e^-60 at its far end
    texs = [_row(24, 1), _row(24, 2), _row(24, 3), _row(24, 4), steep, _row(24, 5)]
    model = FactoredBRDF(texs, [[0.5, 0.4, 0.3], [3.0, 2.0, 4.0]], "pqpd+pqpd", MAPS * 2, kd=(0.0, 0.0, 0.0),
                         interpolation="log", name="steep-sum")
    fac, _ = _fit_planted(model, kd=False, steps=3, start=model)  # LM from the unrepresentable truth
    for t in fac.textures:
        lt = np.log(np.maximum(t, LOG8_FLOOR)).reshape(-1, 3)
        assert np.all(lt.max(axis=0) - lt.min(axis=0) <= LOG8_MAX_SPAN)
    wi, wo = sample_pairs(5000, seed=2)
    gap = np.log(fac.eval(wi, wo, quantize="log8")) - np.log(fac.eval(wi, wo))
    assert np.sqrt(np.mean(gap ** 2)) < 0.05
