"""fit --auto (factor.auto): the budget is respected and counted exactly, the winner is the
least held-out error, the final model is that candidate refitted, bad budgets are refused."""
import numpy as np
import pytest

from brdfactor import open_source
from brdfactor.cli.main import main
from brdfactor.errors import InputError
from brdfactor.factor.auto import (DEFAULT_BUDGET, POLAR3, POLAR_MAX, Candidate, _largest, auto_fit, candidates,
                                   storage_bytes)
from brdfactor.factor.config import FitConfig
from brdfactor.factor.fit import fit
from brdfactor.factor.layouts import get_layout
from brdfactor.factor.model import FactoredBRDF
from brdfactor.factor.system import Problem


@pytest.mark.parametrize("isotropic", [True, False])
@pytest.mark.parametrize("budget", [600, 2000, DEFAULT_BUDGET, 24_000])
def test_every_candidate_fits_the_budget_and_is_counted_as_the_model_counts(isotropic, budget):
    """auto's storage count == FactoredBRDF.storage_bytes of a model of that shape (kd nonzero)."""
    cands = candidates(isotropic, budget)
    assert cands and all(c.storage_bytes() <= budget for c in cands)
    polar = [c for c in cands if any("polar" in m for m in c.options["map"])]
    assert bool(polar) == isotropic  # 1-D factors only for isotropic sources
    for c in cands:
        prob = Problem.make(c.options["layout"], c.options["map"], c.options["resolution"])
        lay = prob.layout
        model = FactoredBRDF([np.full((h, w, 3), 0.5) for h, w in prob.sizes], np.ones((lay.n_terms, 3)),
                             lay, prob.maps, kd=0.1 if c.options["kd"] else None, interpolation="log")
        assert model.storage_bytes(8) == c.storage_bytes()


def test_a_fitted_candidate_has_the_shape_auto_counted():
    c = next(c for c in candidates(True, 2000) if c.options["layout"] == "pqpd+pqpd")
    m = fit(open_source("ggx:alpha=0.3"), FitConfig(samples=2000, validation=0, **c.options), progress=False)
    assert [t.shape[:2] for t in m.textures] == [(1, r) for r in c.options["resolution"]]
    assert m.storage_bytes(8) == c.storage_bytes() - (0 if m.has_kd else 12)


def test_isotropic_candidates_include_a_non_reciprocal_model_within_the_default_budget():
    """Measured tables need not be reciprocal: among the isotropic candidates at the default
    budget is one whose factors at ωi and at ωo are different textures (kd + pqrd+hd+hd)."""
    def non_reciprocal(c):
        factors = get_layout(c.options["layout"]).factors
        at_wi, at_wo = ({t for p, t in factors if p == w} for w in ("wi", "wo"))
        return bool(at_wi and at_wo) and at_wi.isdisjoint(at_wo)

    assert [c.options["layout"] for c in candidates(True, DEFAULT_BUDGET) if non_reciprocal(c)] == ["pqrd+hd+hd"]
    assert not any(non_reciprocal(c) for c in candidates(False, DEFAULT_BUDGET))


def test_the_default_budget_is_the_papers_two_32_maps():
    assert DEFAULT_BUDGET == 6204
    assert storage_bytes("pqp", "parabolic", 32) == DEFAULT_BUDGET


def test_a_budget_below_the_smallest_model_is_an_error():
    with pytest.raises(InputError, match="below the smallest representable model"):
        candidates(True, 100)


def test_auto_keeps_the_least_held_out_error_and_refits_it(monkeypatch):
    from brdfactor.factor import auto as automod

    src = open_source("ggx:alpha=0.25")
    cfg = FitConfig(samples=4000, validation=2000, seed=2, steps=8)
    warm = auto_fit(src, cfg, budget=900, select_pairs=4000, progress=False)
    assert warm.kd.any() and "the model" in warm.meta["solve"]["info"]["start"]  # LM from the selection fit
    monkeypatch.setattr(automod, "WARM_START", False)
    fac = auto_fit(src, cfg, budget=900, select_pairs=4000, progress=False)
    assert fac.meta["auto"]["selected"] == warm.meta["auto"]["selected"]
    auto = fac.meta["auto"]
    rows = auto["candidates"]
    best = min(rows, key=lambda r: r["log_rmse"])
    assert auto["selected"] == best["label"] and best["label"] in auto["why"]
    assert fac.storage_bytes(8) <= 900
    # its λ scaled by selection rows / final rows (3,200 of the 4,000 selection pairs / 4,000)
    assert fac.meta["lam"] == pytest.approx(best["options"]["lam"] * 3200 / 4000, rel=1e-12)
    # without the warm start, the model is exactly that candidate refitted with the final options
    # (on auto's default pairs)
    again = fit(src, cfg.replace(pairs=automod.AUTO_PAIRS, **{**best["options"], "lam": fac.meta["lam"]}),
                progress=False)
    wi = np.array([[0.3, 0.1, 0.948683], [0.0, 0.6, 0.8]])
    wo = np.array([[-0.2, 0.2, 0.959166], [0.5, 0.0, 0.866025]])
    np.testing.assert_array_equal(fac.eval(wi, wo), again.eval(wi, wo))
    # an isotropic glossy model: the polar / sum candidates beat the 2-D products of 2001
    assert any("polar" in m for m in best["options"]["map"])


def test_cli_auto(tmp_path, capsys):
    out = tmp_path / "a.bfac"
    assert main(["fit", "ggx:alpha=0.3", "-o", str(out), "--auto", "--budget", "700", "--samples", "3000",
                 "--validation", "1000", "--steps", "5", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "fit --auto within 700 B" in text and "<- chosen" in text and "why:" in text and out.exists()
    for bad, msg in ((["--auto", "--layout", "hd"], "--auto chooses"), (["--budget", "900"], "add --auto"),
                     (["--auto", "--budget", "-5"], "--budget must be > 0"),
                     (["--auto", "--budget", "10"], "below the smallest")):
        assert main(["fit", "ggx:alpha=0.3", "-o", str(tmp_path / "b.bfac"), "--no-progress", *bad]) == 2
        assert msg in capsys.readouterr().err
        assert not (tmp_path / "b.bfac").exists()


def test_a_sum_model_gives_back_the_unknowns_it_was_built_from():
    """term_unknowns: a sum model (a saved one: textures and α only) -> per-term unknowns
    -> build_sum_model is the same function (the LM warm start of fit --auto's refit)."""
    from brdfactor.factor.fit import build_sum_model, term_unknowns

    maps = ["polar", "polar_sqrt", "polar"] * 2
    rng = np.random.default_rng(3)
    tex = [np.exp(-rng.random((1, 16, 3))) for _ in maps]
    fac = FactoredBRDF(tex, [[2.0, 1.0, 0.5], [0.3, 0.4, 0.5]], "pqpd+pqpd", maps, kd=[0.01, 0.02, 0.03],
                       interpolation="log")
    prob = Problem.make("pqpd+pqpd", maps, [16] * 6)
    X = term_unknowns(fac, prob)
    again = build_sum_model(prob, X, [np.ones(len(x), bool) for x in X], fac.kd, interpolation="log")
    from brdfactor.directions import sample_pairs

    wi, wo = sample_pairs(500, seed=1)
    np.testing.assert_allclose(again.eval(wi, wo), fac.eval(wi, wo), rtol=1e-12)
    with pytest.raises(InputError, match="not of this fit's layout"):
        term_unknowns(fac, Problem.make("pqpd+pqpd", maps, [8] * 6))


def test_auto_samples_a_sharp_measured_highlight_instead_of_extrapolating_it():
    """RGL malachite's highlight is ~1° wide (peak 7.5e5 sr⁻¹): uniform pairs almost never land
    on it, and smoothness alone sets its texels (here 0.1x the peak, near-peak log RMSE 4.0).
    fit --auto's default pairs (mixed) sample it: the 8-bit model's peak within 2x of the
    source's and its near-peak log RMSE below 1.5 (measured 0.73x and 0.91)."""
    from brdfactor.directions.rusinkiewicz import from_rusinkiewicz
    from brdfactor.testing import shared_path

    src = open_source(str(shared_path("rgl", "cc_green_malachite_rgb.bsdf")))
    rng = np.random.default_rng(0)
    n = 20000
    wi, wo = from_rusinkiewicz(rng.random(n) ** 2 * 0.1, rng.random(n) * 2 * np.pi, rng.random(n) * 1.2,
                               rng.random(n) * 2 * np.pi)  # θh < 5.7°, densest at the peak
    keep = (wi[:, 2] > 0.05) & (wo[:, 2] > 0.05)
    wi, wo = wi[keep], wo[keep]
    f = src.eval(wi, wo)
    maps = list(POLAR3) + ["concentric", "concentric"]  # kd + a polar product + an hd term of 2-D maps
    res = _largest("pqpd+hd", maps, True, DEFAULT_BUDGET, fixed=POLAR_MAX)
    cand = [Candidate("pqpd+hd", {"layout": "pqpd+hd", "map": maps, "resolution": res, "lam": 0.01, "kd": True})]
    fac = auto_fit(src, FitConfig(samples=40000, validation=0, steps=8), select_pairs=8000, progress=False,
                   candidates_=cand)
    g = fac.eval(wi, wo, quantize="log8")
    pos = f > 0
    assert 0.5 < g.max() / f.max() < 2.0
    assert np.sqrt(np.mean((np.log(g[pos]) - np.log(f[pos])) ** 2)) < 1.5
