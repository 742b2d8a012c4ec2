"""The fit's own error reports are errors against the *source*: held-out and validation
figures recomputed independently agree with the reported ones, are ≈ 0 when the data lie
in the model class and clearly > 0 when they do not; and the metrics give known answers."""
import numpy as np
import pytest

from brdfactor.base.source import SampleSet
from brdfactor.factor.fit import fit
from brdfactor.factor.metrics import errors, evaluate
from brdfactor.testing import TOL

from . import _independent as ref
from ._fitdata import Blinn, planted


def test_metrics_of_a_ten_percent_overestimate():
    """f̂ = 1.1 f everywhere: rel RMS = max rel = 0.1, log RMSE = log 1.1 (float and the
    model's own evaluate(), whose reference is the given f, not the model)."""
    wi, wo = ref.pairs(500, seed=3)
    f = Blinn().eval(wi, wo)
    e = errors(1.1 * f, f, wi=wi, wo=wo)
    assert e["rel_rms"] == pytest.approx(0.1, rel=1e-12) and e["max_rel"] == pytest.approx(0.1, rel=1e-12)
    assert e["log_rmse"] == pytest.approx(np.log(1.1), rel=1e-12)
    c = np.clip(wi[:, 2], 0, 1) * np.clip(wo[:, 2], 0, 1)
    cos_rmse = np.sqrt(np.sum(c[:, None] * (0.1 * f) ** 2) / (3 * c.sum()))
    assert e["cos_rmse"] == pytest.approx(cos_rmse, rel=1e-12)
    fac = planted(8, "pqr")
    ev = evaluate(fac, wi, wo, fac.eval(wi, wo) / 1.1)
    assert ev["float"]["rel_rms"] == pytest.approx(0.1, rel=1e-12)
    assert ev["float"]["log_rmse"] == pytest.approx(np.log(1.1), rel=1e-12)
    assert ev["8bit"]["log_rmse"] == pytest.approx(np.log(1.1), abs=0.02)  # + the log8 code steps


@pytest.mark.parametrize("layout", ["pqr", "hd"])
def test_held_out_error_is_zero_on_exactly_representable_data(layout):
    """Scattered measurements of a BRDF in the model class: every held-out value
    (K-fold, predicted by the model fitted without its fold) is reproduced: pooled
    held-out error ≈ 0, and every single held-out value (each prediction against its own
    measurement, every measurement and channel counted once) within a few per cent."""
    n = 3000
    src = ref.Measured(ref.ExpLinear(ref.EXACT_TERMS[layout]), n, seed=4)
    fac = fit(src, layout=layout, resolution=8, lam=1e-8, cv=4, progress=False)
    val = fac.meta["errors"]["validation"]
    assert val["kind"].startswith("4-fold")
    assert val["float"]["count"] == 3 * n
    assert val["float"]["rel_rms"] <= TOL["cv_exact"]
    assert val["float"]["max_rel"] <= TOL["cv_exact_max"]


def test_held_out_error_of_a_misfit_matches_an_independent_cross_validation():
    """Scattered measurements not in the model class: the reported K-fold held-out error
    agrees with an independent K-fold (own folds, own fits, own pooling), and is clearly
    larger than zero."""
    n, k = 4000, 5
    wi, wo = ref.pairs(n, seed=5)
    f = Blinn().eval(wi, wo)
    opts = dict(layout="pqp", resolution=8, lam=0.1, progress=False)
    fac = fit(SampleSet(wi, wo, f), cv=k, **opts)
    reported = fac.meta["errors"]["validation"]["float"]
    perm = np.random.default_rng(17).permutation(n)
    pred = np.empty_like(f)
    for i in range(k):
        test = perm[i::k]
        train = np.setdiff1d(perm, test)
        m = fit(SampleSet(wi[train], wo[train], f[train]), validation=0, **opts)
        pred[test] = m.eval(wi[test], wo[test])
    mine = ref.rel_rms(pred, f)
    assert mine > 0.01
    assert reported["rel_rms"] == pytest.approx(mine, rel=TOL["validation_agree"])
    # held out is not better than in-sample
    assert reported["rel_rms"] >= fac.meta["errors"]["fit"]["float"]["rel_rms"]


def test_validation_error_is_against_fresh_evaluations_of_the_source():
    """An analytic source the model cannot represent exactly: the reported validation
    error (fresh random pairs) agrees with the error at the test's own fresh pairs, and
    is clearly > 0; a source in the model class gets ≈ 0 by the same computation."""
    src = Blinn()
    fac = fit(src, resolution=8, samples=20_000, progress=False, validation=20_000)
    wi, wo = ref.pairs(20_000, seed=6)
    mine = ref.rel_rms(fac.eval(wi, wo), src.eval(wi, wo))
    reported = fac.meta["errors"]["validation"]["float"]["rel_rms"]
    assert mine > 0.01
    assert reported == pytest.approx(mine, rel=TOL["validation_agree"])
    exact = ref.ExpLinear(ref.EXACT_TERMS["pqr"])
    fe = fit(exact, layout="pqr", resolution=8, samples=20_000, lam=1e-8, progress=False, validation=5000)
    assert fe.meta["errors"]["validation"]["float"]["rel_rms"] <= TOL["planted_fit"]


def test_one_kfold_splitter_partitions_and_keeps_groups_together():
    """kfold_rows: a partition of the rows, groups never split, fold sizes within one
    group, the same folds for the same seed (and the evaluation's fold_rows is it)."""
    from brdfactor.evaluation.evaluate import EVALUATION_FOLDS, fold_rows
    from brdfactor.factor.cv import kfold_rows

    groups = np.repeat(np.arange(50), 3)  # 3 rotated copies of each of 50 measurements
    folds = kfold_rows(groups, 4, seed=2)
    assert np.array_equal(np.sort(np.concatenate(folds)), np.arange(150))
    for f in folds:
        assert set(groups[f]).isdisjoint(set(np.setdiff1d(groups, groups[f])))
    assert max(map(len, folds)) - min(map(len, folds)) <= 3
    assert all(np.array_equal(a, b) for a, b in zip(folds, kfold_rows(groups, 4, seed=2)))
    n = 205
    perm = np.random.default_rng([3, EVALUATION_FOLDS]).permutation(n)  # the 0.2 splitter, by hand
    assert all(np.array_equal(a, np.sort(perm[i::5])) for i, a in enumerate(fold_rows(n, 5, seed=3)))


def test_large_interpolated_sample_sets_validate_on_held_out_measurements():
    """A sample set too large for K-fold CV whose eval is only an interpolant is validated
    on held-out measurements of a model refitted without them — never on the
    interpolant (which is not even built)."""
    from brdfactor.directions import sample_pairs
    from brdfactor.formats.scattered import ScatteredSource

    src0 = ref.ExpLinear(ref.EXACT_TERMS["hd"])
    wi, wo = sample_pairs(60_000, seed=4)
    src = ScatteredSource(SampleSet(wi, wo, src0.eval(wi, wo)), "big set", reciprocal=False)
    fac = fit(src, layout="hd", resolution=8, lam=1e-8, validation=5000, progress=False)
    val = fac.report.errors["validation"]
    assert "held-out measurements" in val["kind"] and "refitted" in val["kind"]
    assert val["float"]["count"] >= 3 * 4000  # about 5000 measurements, 3 channels
    assert val["float"]["rel_rms"] <= TOL["planted_fit"] * 10  # exactly representable data
    assert "interpolant" not in src.__dict__  # never built


def test_held_out_validation_is_an_independent_refit_without_the_held_out_rows():
    """The held-out validation of a large interpolated sample set equals, by hand: the
    same fold of kfold_rows held out, a fit of the other measurements alone, its error on
    the held-out ones (a misfit, so training on the held-out rows too would differ)."""
    from brdfactor.directions import sample_pairs
    from brdfactor.factor.cv import kfold_rows
    from brdfactor.formats.scattered import ScatteredSource

    wi, wo = sample_pairs(60_000, seed=6)
    f = Blinn().eval(wi, wo)
    src = ScatteredSource(SampleSet(wi, wo, f), "big set", reciprocal=False)
    opts = dict(layout="pqp", resolution=6, lam=0.1, progress=False)
    val = fit(src, validation=6000, **opts).report.errors["validation"]
    test = kfold_rows(np.arange(len(wi)), 10, seed=0)[0]
    train = np.setdiff1d(np.arange(len(wi)), test)
    alone = fit(SampleSet(wi[train], wo[train], f[train]), validation=0, **opts)
    mine = errors(alone.eval(wi[test], wo[test]), f[test], None, wi[test], wo[test])
    assert val["float"]["count"] == mine["count"]
    np.testing.assert_allclose(val["float"]["rel_rms"], mine["rel_rms"], rtol=1e-6)
    assert val["float"]["rel_rms"] > 0.01


def test_the_fit_and_its_held_out_refit_share_one_pass_and_agree_with_two(monkeypatch):
    """The one-pass path (normal equations of the held-out rows and of the rest summed for
    the fit; the refit by PCG preconditioned with the fit's Cholesky factor) gives the model
    and the held-out errors of two separate passes and factorizations."""
    from brdfactor.directions import sample_pairs
    from brdfactor.factor import fit as fitmod
    from brdfactor.formats.scattered import ScatteredSource

    wi, wo = sample_pairs(60_000, seed=8)
    src = ScatteredSource(SampleSet(wi, wo, Blinn().eval(wi, wo)), "big set", reciprocal=False)
    opts = dict(layout="pqp", resolution=8, lam=0.1, validation=4000, progress=False)
    one = fit(src, **opts)
    assert "held-out measurements" in one.report.errors["validation"]["kind"]
    monkeypatch.setattr(fitmod, "SPLIT_MAX", 0)  # the two-pass path
    two = fit(src, **opts)
    for a, b in zip(one.textures, two.textures):
        np.testing.assert_allclose(a, b, rtol=TOL["solver_agree"])
    for q in ("float", "8bit"):
        va, vb = one.report.errors["validation"][q], two.report.errors["validation"][q]
        assert va["count"] == vb["count"]
        np.testing.assert_allclose(va["rel_rms"], vb["rel_rms"], rtol=TOL["solver_agree"])


def test_normal_equations_of_disjoint_row_sets_add_up():
    """G, r and the weights of rows A plus those of rows B are those of A ∪ B, and those of
    A ∪ B less B's are A's (masked values included: their per-channel corrections add too)."""
    from brdfactor.directions import sample_pairs
    from brdfactor.factor.system import Problem, Samples, normal_equations

    rng = np.random.default_rng(1)
    wi, wo = sample_pairs(3000, seed=9)
    c = np.ones((3000, 3))
    c[rng.choice(3000, 200, replace=False), 1] = 0.0  # masked in one channel: corrections
    data = Samples(wi, wo, rng.normal(size=(3000, 3)), c)
    prob = Problem.make("pqp", "parabolic", 6)
    mask = rng.random(3000) < 0.3
    whole = normal_equations(prob, data)
    parts = normal_equations(prob, data, rows=mask) + normal_equations(prob, data, rows=~mask)
    np.testing.assert_allclose(parts.G, whole.G, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(parts.r, whole.r, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(parts.weight, whole.weight, rtol=1e-12)
    assert parts.n_samples == whole.n_samples
    assert parts.corr[1] is None and whole.corr[1] is None  # rows valid in channels 0 and 2 only
    for ch in (0, 2):
        np.testing.assert_allclose(parts.corr[ch].toarray(), whole.corr[ch].toarray(), rtol=1e-12, atol=1e-9)
    # the one-pass split of holdout_split: (all rows, the fold) together, and all less the fold
    # is the rest
    both, fold = normal_equations(prob, data, fold=mask, chunk=500)  # several chunks, both threads
    rest = normal_equations(prob, data, rows=~mask)
    for got, want in ((both, whole), (fold, normal_equations(prob, data, rows=mask)), (both - fold, rest)):
        np.testing.assert_allclose(got.G, want.G, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(got.r, want.r, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(got.weight, want.weight, rtol=1e-12)
        assert got.n_samples == want.n_samples
        for ch in (0, 2):
            np.testing.assert_allclose(got.corr[ch].toarray(), want.corr[ch].toarray(), rtol=1e-12, atol=1e-9)
