"""Methods registry, evaluate() and the cross-validated evaluation."""
import math

import numpy as np
import pytest

from brdfactor import open_source
from brdfactor.errors import SpecError
from brdfactor.evaluation import evaluate, get_method, parse_methods
from brdfactor.evaluation.evaluate import (_Stored, brdf_errors, image_metrics, cross_validated_evaluate, fold_rows,
                                           TrainingSource, held_out_image_metrics, subset)
from brdfactor.formats._scattered_interp import ScatteredInterpolant
from brdfactor.directions.sampling import sample_pairs
from brdfactor.evaluation.methods import METHODS, PAPER_OPTIONS, TEXEL_BUDGET, Method
from brdfactor.testing import TOL, shared_path


def test_registry_names_and_errors():
    for name in ("paper", "best", "svd1", "svd-hd", "svd-k", "normalized", "nmf", "nmf-vh", "nmf-hd"):
        m = get_method(name)
        assert m.name == name and m.description and m.family in ("homomorphic", "separable")
    with pytest.raises(SpecError, match="valid choices: .*paper"):
        get_method("nope")
    assert [m.name for m in parse_methods("paper, svd1,paper")] == ["paper", "svd1"]
    assert [m.name for m in parse_methods("all")] == list(METHODS)
    assert METHODS["paper"].options["solver"] == "qmr" and METHODS["paper"].options["weights"] == "uniform"


@pytest.mark.parametrize("name", ["svd1", "svd-hd", "svd-k", "svd-k-hd", "normalized", "normalized-hd", "nmf",
                                  "nmf-vh", "nmf-hd"])
def test_baselines_fit_at_equal_storage(name):
    model = get_method(name).fit(open_source("blinn-phong:n=20"), seed=0)
    assert model.texel_count <= TEXEL_BUDGET and model.texel_count >= 0.95 * TEXEL_BUDGET
    # 8-bit storage: 3 bytes a texel plus at most 12 bytes of scales per texture
    assert abs(model.storage_bytes(8) - 3 * TEXEL_BUDGET) <= 12 * 8
    assert model.meta["method"] == name and model.meta["fit_time_s"] >= 0


def test_evaluate_analytic_finite_and_self_exact():
    m = get_method("paper")
    fac = m.fit(open_source("ggx-aniso"), seed=0, samples=8000)
    assert fac.texel_count == TEXEL_BUDGET
    r = evaluate(open_source("ggx-aniso"), fac, validation=4000, image_size=32)
    for k in ("rel_rms", "rel_rms_trim", "log_rmse", "cos_rmse", "max_rel", "rel_rms_float", "rel_rms_trim_float",
              "psnr_sphere", "flip_sphere"):
        assert math.isfinite(r[k]), k
    for q in ("", "_float"):  # the flat figures are the validation set's; trimmed ≤ full
        assert r["rel_rms_trim" + q] == r["validation"]["8bit" if not q else "float"]["rel_rms_trim"]
        assert r["rel_rms_trim" + q] <= r["rel_rms" + q]
    assert r["validation"]["8bit"]["count"] > 0.99 * 3 * 4000  # GGX is > 0 above the horizon
    # the paper's model: linear lookups of unorm8 texels, plus alpha
    assert r["storage_bytes"] == fac.storage_bytes(8) == 3 * TEXEL_BUDGET + 12
    assert fac.interpolation == "linear" and r["validation"]["encoding"] == "unorm8"
    assert r["fit_time_s"] == fac.meta["fit_time_s"]
    # an approximation evaluated against itself: zero float error, identical images
    s = evaluate(fac, fac, validation=2000, image_size=24)
    assert s["rel_rms_float"] == 0 and s["max_rel_float"] == 0
    assert s["rel_rms"] > 0  # 8-bit textures differ from the float model
    # images: the 8-bit model as the reference source gives identical images (PSNR inf, FLIP 0)
    im = image_metrics(_Stored(fac, fac.storage_8bit), fac, ("sphere",), 24)["sphere"]
    assert np.isinf(im["psnr"]) and im["flip"] == 0


def test_log_rmse_clamps_nonpositive_predictions():
    wi = np.array([[0.0, 0.0, 1.0]] * 2)
    f = np.array([[1.0] * 3, [2.0] * 3])

    class Zero:
        def eval(self, wi, wo, check=False, quantize=None):
            return np.array([[0.0] * 3, [-1.0] * 3])

    e = brdf_errors(Zero(), wi, wi, f)["float"]
    assert e["log_rmse"] == pytest.approx(np.log(1e3))
    assert e["rel_rms"] == pytest.approx(np.sqrt((1 + 1.5 ** 2) / 2))


@pytest.mark.slow
def test_best_vs_paper_on_anisotropic_ggx():
    """`best` should beat `paper` on a simple anisotropic analytic BRDF (measured, not forced:
    see the report; this pins what the study found at a small sample count)."""
    src = open_source("ggx-aniso:alpha_x=0.15,alpha_y=0.45")
    res = {}
    for name in ("paper", "best"):
        fac = get_method(name).fit(src, seed=1, samples=15000)
        res[name] = evaluate(src, fac, validation=8000, seed=2, image_size=48)
    assert res["best"]["rel_rms_float"] < res["paper"]["rel_rms_float"]
    assert res["best"]["psnr_sphere"] > res["paper"]["psnr_sphere"]


def test_folds_partition():
    folds = fold_rows(205, 5, seed=3)
    allrows = np.sort(np.concatenate(folds))
    assert np.array_equal(allrows, np.arange(205))
    assert {len(f) for f in folds} == {41}


def test_cross_validated_evaluate_curet():
    import brdfactor

    path = shared_path("curet", "abrdf.dat")
    src = brdfactor.open_source(f"{path}#5")
    ss = src.samples()
    fast = Method("paper-fast", "paper settings, fast solver", "homomorphic", {**PAPER_OPTIONS, "solver": "fast"})
    res, model = cross_validated_evaluate(src, fast, k=5, seed=0, image_size=24)
    assert res["validation"]["kind"] == "5-fold held-out measurements"
    assert res["validation"]["float"]["count"] == int(ss.valid.sum())  # every measurement once
    assert math.isfinite(res["rel_rms"]) and math.isfinite(res["psnr_sphere"])
    # held out is harder than in-sample: the full model's error on its own fit data is smaller
    ins = evaluate(src, model, image_size=24)
    assert ins["validation"]["kind"].startswith("205 measurements (not held out")
    assert res["rel_rms_float"] > ins["rel_rms_float"]
    # both against the measurements themselves: the in-sample figure recomputed here
    ok = ss.valid
    mine = np.sqrt(np.mean(((model.eval(ss.wi, ss.wo) - ss.f)[ok] / ss.f[ok]) ** 2))
    assert ins["rel_rms_float"] == pytest.approx(mine, rel=1e-9) and mine > 0.05
    # the training source of a fold knows only its rows
    tr = TrainingSource(subset(ss, np.arange(100)), src)
    assert len(tr.samples()) == 100 and "training folds" in tr.name


class _Memorise(Method):
    """A 'method' that returns its training data's interpolant: it reproduces every value it
    has seen and knows nothing else."""

    def fit(self, source, seed=0, *, samples=None, progress=False):
        ss = source.samples()

        class Memorised:
            meta = {"method": "memorise"}
            texel_count = len(ss)
            storage_8bit = None
            interp = ScatteredInterpolant(ss.wi, ss.wo, ss.f, ss.valid, reciprocal=True)

            def storage_bytes(self, bits):
                return 12 * len(ss)

            def eval(self, wi, wo, check=False, quantize=None):
                return self.interp(wi, wo)

        return Memorised()


def test_held_out_image_scores_only_what_a_method_did_not_see():
    """The held-out sphere image interpolates each method's held-out predictions with the
    reference's own weights: exact predictions reproduce the reference, a uniform error is
    seen uniformly (the interpolant is linear in the values), and a memoriser of its fit
    data — perfect on the interpolant image it was fitted to — is not perfect there."""
    path = shared_path("curet", "abrdf.dat")
    src = open_source(f"{path}#5")
    ss = src.samples()
    exact = held_out_image_metrics(src, ss.f, size=24)["sphere"]
    assert exact["psnr"] == math.inf or exact["psnr"] > 90
    wi, wo = sample_pairs(2000, seed=1)[:2]
    scaled = src.interpolant.with_values(1.1 * ss.f)
    np.testing.assert_allclose(scaled(wi, wo), 1.1 * src.interpolant(wi, wo), rtol=TOL["scattered_interp"])
    res, _ = cross_validated_evaluate(src, _Memorise("memorise", "training interpolant", "separable"),
                                      k=5, seed=0, image_size=24)
    assert res["psnr_sphere"] == math.inf or res["psnr_sphere"] > 90  # its full fit *is* the reference
    assert res["psnr_sphere_heldout"] < 60 and res["images"]["sphere_heldout"]["note"]
    # the same image from the memoriser's held-out predictions computed here, fold by fold
    held = np.empty_like(ss.f)
    for test in fold_rows(len(ss), 5, seed=0):
        train = np.setdiff1d(np.arange(len(ss)), test)
        held[test] = ScatteredInterpolant(ss.wi[train], ss.wo[train], ss.f[train], ss.valid[train])(
            ss.wi[test], ss.wo[test])
    mine = held_out_image_metrics(src, held, size=24)["sphere"]["psnr"]
    assert mine == pytest.approx(res["psnr_sphere_heldout"], rel=1e-9)


def test_paper_fast_is_paper():
    """`paper-fast` solves the paper's system directly: the same model as QMR."""
    from brdfactor.testing import TOL

    a = get_method("paper").fit(open_source("blinn-phong:n=40"), seed=0, samples=5000)
    b = get_method("paper-fast").fit(open_source("blinn-phong:n=40"), seed=0, samples=5000)
    wi = np.array([[0.3, 0.1, np.sqrt(1 - 0.1)], [0.0, 0.0, 1.0]])
    wo = np.array([[-0.2, 0.4, np.sqrt(1 - 0.2)], [0.6, 0.0, 0.8]])
    assert a.meta["solver"] == "qmr" and b.meta["solver"] == "fast"
    np.testing.assert_allclose(a.eval(wi, wo), b.eval(wi, wo), rtol=20 * TOL["solver_agree"])


def test_best_is_fit_auto_dense_and_scattered():
    """`best` is exactly fit --auto: candidates by held-out error on dense sources, the pqpd
    product with λ by CV on scattered measurements."""
    from brdfactor.factor.auto import SCATTERED

    best = get_method("best")
    assert best.options_for(open_source("ggx")) == {"auto": True}
    fac = best.fit(open_source("blinn-phong:n=20"), seed=0, samples=4000)
    assert fac.storage_8bit == "log8" and fac.meta["auto"]["selected"] and fac.storage_bytes(8) <= 6204
    assert SCATTERED["lam"] == "auto" and SCATTERED["layout"] == "pqpd" and min(SCATTERED["lam_grid"]) >= 0.5
    curet = open_source(f"{shared_path('curet', 'abrdf.dat')}#3")
    assert best.options_for(curet) == {"auto": True}


def test_specs_are_resolved_at_the_edge():
    """Below the API and the CLI, the evaluation takes BRDFSources: a spec is refused with
    a message that says how to open it (no silent second resolution path)."""
    from brdfactor.errors import InputError

    with pytest.raises(InputError, match="open_source"):
        get_method("paper-fast").fit("lambert", seed=0)
    with pytest.raises(InputError, match="open_source"):
        evaluate("lambert", open_source("lambert"), validation=10, images=())
