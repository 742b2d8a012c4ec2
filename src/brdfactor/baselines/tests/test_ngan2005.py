"""The Lambert + GGX fits of baselines/ngan2005 (methods ggx1, ggx2): planted recovery,
the analytic Jacobian, the two-lobe guarantee, a real material, the evaluation."""
from __future__ import annotations

import numpy as np
import pytest

from brdfactor import open_source
from brdfactor.baselines.ngan2005 import Layout, MicrofacetFit, Objective, _fit_data, fit_ngan2005
from brdfactor.directions import sample_pairs
from brdfactor.errors import InputError
from brdfactor.evaluation import get_method
from brdfactor.evaluation.evaluate import fit_and_evaluate
from brdfactor.testing import TOL, shared_path

from ._common import log_errors_vs_constant

ISO = "ggx:alpha=0.15,f0=0.2/0.4/0.8,ks=0.6/0.5/0.4,kd=0.3/0.2/0.1"
ANISO = "ggx-aniso:alpha_x=0.08,alpha_y=0.3,f0=0.3/0.5/0.7,ks=0.5,kd=0.2/0.3/0.1"


def _close(a, b):
    return np.allclose(a, b, rtol=TOL["ggx_planted"], atol=TOL["ggx_planted"])


@pytest.mark.parametrize("spec", [ISO, ANISO])
def test_recovers_planted_ggx(spec):
    src = open_source(spec)
    model = fit_ngan2005(src, lobes=1, samples=3000, seed=1)
    p = model.meta["params"]
    (lobe,) = p["lobes"]
    ax, ay = (src.alpha, src.alpha) if src.isotropic else (src.alpha_x, src.alpha_y)
    assert _close([lobe["alpha_x"], lobe["alpha_y"]], [ax, ay]), lobe
    assert _close(lobe["f0"], src.f0) and _close(lobe["ks"], src.ks) and _close(p["kd"], src.kd), p
    assert model.meta["anisotropic"] is (not src.isotropic) and model.isotropic is src.isotropic
    assert model.meta["objective"]["log_rmse"] < TOL["ggx_planted"]
    # the fitted model is the planted ggx / ggx-aniso model itself
    (scale, term), = model.terms
    assert scale == 1.0 and term.model_name == src.model_name
    wi, wo = sample_pairs(500, seed=5)
    f = src.eval(wi, wo)
    assert np.allclose(model.eval(wi, wo), f, rtol=TOL["ggx_planted"], atol=0)
    assert np.allclose(model.eval(wi, wo, quantize="float32"), f, rtol=1e-6, atol=0)
    n = 10 if src.isotropic else 11
    assert model.n_params == n and model.storage_bytes(8) == 4 * n and model.texel_count == 0
    assert model.meta["iterations"]["nfev"] >= 0 and model.meta["starts"]["1"]["starts"]


@pytest.mark.parametrize("layout", [Layout(1, False), Layout(2, True)])
def test_jacobian_is_the_derivative_of_the_residuals(layout):
    src = open_source(ANISO)
    ob = Objective(*_fit_data(src, 400, 0, "solid-angle", False)[0], layout)
    lobes = [(0.12, 0.25, [0.3, 0.5, 0.6], [0.5, 0.4, 0.3]), (0.5, 0.4, [0.1, 0.2, 0.3], [0.1, 0.2, 0.1])]
    theta = layout.pack([0.2, 0.1, 0.3], lobes[:layout.lobes])
    jac = ob.jacobian(theta)
    num = np.empty_like(jac)
    for k in range(layout.size):
        e = np.zeros(layout.size)
        e[k] = 1e-6
        num[:, k] = (ob.residuals(theta + e) - ob.residuals(theta - e)) / 2e-6
    assert np.abs(jac - num).max() <= TOL["ggx_jacobian"] * np.abs(jac).max()
    # the objective's model is MicrofacetFit's evaluation, also where ks + kd > 1 (scaled terms)
    big = layout.pack([0.9, 0.8, 0.7], [(a, b, f0, 3 * np.asarray(ks)) for a, b, f0, ks in lobes[:layout.lobes]])
    for th in (theta, big):
        model = MicrofacetFit(th[:3], [layout.lobe(th, k) for k in range(layout.lobes)])
        assert np.allclose(model.eval(ob.wi, ob.wo), ob.model(th)[0], rtol=TOL["model_exact"], atol=0)


def test_two_lobes_never_worse_than_one():
    src = open_source("ward:alpha_x=0.1,alpha_y=0.1,rho_s=0.2,rho_d=0.4")  # not in the GGX class
    one = fit_ngan2005(src, lobes=1, samples=2500, seed=2)
    two = fit_ngan2005(src, lobes=2, samples=2500, seed=2)
    assert two.meta["data"] == one.meta["data"]
    assert two.meta["objective"]["cost"] <= one.meta["objective"]["cost"]
    assert one.meta["objective"]["log_rmse"] > 0.01  # a real test: one lobe does not fit exactly
    assert len(two.lobes) == 2 and two.storage_bytes() == 4 * 17
    assert two.meta["starts"]["1"]["selected"] == one.meta["starts"]["1"]["selected"]


def test_neural_brdf_beats_a_constant():
    src = open_source(str(shared_path("merl-nbrdf", "gold-paint.h5")))
    model = fit_ngan2005(src, lobes=1, samples=4000, seed=0)
    e_fit, e_const = log_errors_vs_constant(model, src)
    assert e_fit < TOL["beat_constant"] * e_const, (e_fit, e_const)


@pytest.mark.parametrize("name, spec, nbytes", [("ggx1", ISO, 40), ("ggx2", ANISO, 76)])
def test_methods_run_through_the_evaluation(name, spec, nbytes, tmp_path):
    method = get_method(name)
    assert method.family == "analytic-fit"
    res, model = fit_and_evaluate(open_source(spec), method, validation=2000, images=(), samples=1500)
    assert res["method"] == name and model.meta["method"] == name and res["protocol"] == "validation pairs"
    assert res["storage_bytes"] == nbytes and res["texels"] == 0 and res["fit_time_s"] > 0
    assert res["log_rmse"] < 1e-3 and res["validation"]["encoding"] == "float32"
    back = MicrofacetFit.load(model.save(tmp_path / f"{name}.npz"))
    wi, wo = sample_pairs(200, seed=3)
    assert np.array_equal(back.eval(wi, wo), model.eval(wi, wo)) and back.meta["params"] == model.meta["params"]


def test_scattered_source_is_cross_validated():
    src = open_source(f"{shared_path('curet', 'abrdf.dat')}#5")
    res, model = fit_and_evaluate(src, "ggx1", images=(), k=3)
    assert res["protocol"] == "cross-validated" and model.meta["data"]["origin"] == "measurements"
    assert np.isfinite(res["log_rmse"]) and res["log_rmse"] < 1.0


def test_bad_options():
    src = open_source(ISO)
    with pytest.raises(InputError, match="lobes"):
        fit_ngan2005(src, lobes=3)
    with pytest.raises(InputError, match="weights"):
        fit_ngan2005(src, weights="nope")
