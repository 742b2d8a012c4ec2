"""evaluate() and cross_validated_evaluate() measure the approximation against the
*source*, each prediction against its own measurement: known answers (a 10 %
overestimate), exact recovery held out, and agreement with independent recomputation."""
import importlib
import math

import numpy as np
import pytest

from brdfactor.base.source import BRDFSource
from brdfactor.evaluation.evaluate import TrainingSource, cross_validated_evaluate, evaluate, fold_rows, subset
from brdfactor.evaluation.methods import Method
from brdfactor.factor.tests import _independent as ref
from brdfactor.factor.tests._fitdata import Blinn
from brdfactor.testing import TOL

#: a small homomorphic method whose model class holds ref.EXACT_TERMS["pqr"]
EXACT = Method("exact-pqr", "pqr 8x8, log interpolation", "homomorphic",
               {"layout": "pqr", "map": "parabolic", "resolution": 8, "lam": 1e-8, "interpolation": "log"})
SMALL = Method("small-pqp", "pqp 8x8", "homomorphic",
               {"layout": "pqp", "map": "parabolic", "resolution": 8, "lam": 0.1, "interpolation": "log"})


class Scaled(BRDFSource):
    """1.1 × a source, with the interface evaluate() needs of an approximation."""

    name = "scaled"

    def __init__(self, src, factor=1.1):
        self.src, self.factor, self.meta = src, factor, {"method": "scaled", "fit_time_s": 0.0}
        self.texel_count = 0

    def eval(self, wi, wo, *, check=True, quantize=None):
        return self.factor * self.src.eval(wi, wo, check=check)

    def _eval(self, wi, wo):  # pragma: no cover - eval is overridden
        raise AssertionError

    def storage_bytes(self, bits=8):
        return 0


@pytest.mark.parametrize("measured", [False, True])
def test_a_ten_percent_overestimate_scores_its_known_errors(measured):
    """approx = 1.1 × source: rel RMS and max rel 0.1, log RMSE log 1.1, at fresh pairs
    (analytic source) and at the measurements (scattered source) — whatever the storage."""
    src = ref.Measured(Blinn(), 500, seed=1) if measured else Blinn()
    r = evaluate(src, Scaled(src), validation=3000, images=())
    for suffix in ("", "_float"):
        assert r["rel_rms" + suffix] == pytest.approx(0.1, rel=1e-9)
        assert r["rel_rms_trim" + suffix] == pytest.approx(0.1, rel=1e-9)  # no outliers: the same
        assert r["max_rel" + suffix] == pytest.approx(0.1, rel=1e-9)
        assert r["log_rmse" + suffix] == pytest.approx(math.log(1.1), rel=1e-9)
    assert r["validation"]["float"]["count"] == 3 * (500 if measured else 3000)


class Spiked(Scaled):
    """1.1 × a source, and 1000 × on the first *spikes* pairs of every call."""

    def __init__(self, src, spikes):
        super().__init__(src)
        self.spikes = spikes

    def eval(self, wi, wo, *, check=True, quantize=None):
        out = super().eval(wi, wo, check=check, quantize=quantize)
        out[:self.spikes] *= 1000 / 1.1
        return out


def test_trimmed_rel_rms_leaves_out_the_worst_tenth_of_a_percent_of_pairs():
    """5,000 fresh pairs, the worst 5 (0.1 %) 1000× off: rel RMS is theirs, the trimmed
    figure (8-bit and float) the others' 0.1; a sixth spike stays in."""
    src = Blinn()
    r = evaluate(src, Spiked(src, 5), validation=5000, images=())
    for suffix in ("", "_float"):
        assert r["rel_rms" + suffix] > 10
        assert r["rel_rms_trim" + suffix] == pytest.approx(0.1, rel=1e-9)
    assert evaluate(src, Spiked(src, 6), validation=5000, images=())["rel_rms_trim"] > 10


def test_evaluate_error_is_against_fresh_evaluations_of_the_source():
    """A fit the model cannot make exact: evaluate()'s error agrees with the error at the
    test's own fresh pairs and is clearly > 0 (an approximation compared with itself
    would score 0)."""
    src = Blinn()
    fac = SMALL.fit(src, seed=0, samples=20_000)
    r = evaluate(src, fac, validation=20_000, seed=3, images=())
    wi, wo = ref.pairs(20_000, seed=7)
    mine = ref.rel_rms(fac.eval(wi, wo), src.eval(wi, wo))
    assert mine > 0.01
    assert r["rel_rms_float"] == pytest.approx(mine, rel=TOL["validation_agree"])


def test_cross_validated_evaluate_is_exact_on_representable_data():
    """Scattered measurements in the method's model class: every held-out measurement is
    predicted by its fold's model (pooled error ≈ 0, each value within a few per cent,
    every measurement and channel counted once)."""
    n = 3000
    src = ref.Measured(ref.ExpLinear(ref.EXACT_TERMS["pqr"]), n, seed=2)
    res, _ = cross_validated_evaluate(src, EXACT, k=5, seed=0, images=())
    val = res["validation"]["float"]
    assert res["validation"]["kind"] == "5-fold held-out measurements"
    assert val["count"] == 3 * n
    assert val["rel_rms"] <= TOL["cv_exact"] and val["max_rel"] <= TOL["cv_exact_max"]


def test_cross_validated_evaluate_matches_an_independent_replay():
    """Not in the model class: the pooled held-out errors equal those of the test's own
    loop over the same folds (fold_rows), each fold's model fitted on a TrainingSource of
    the other folds and compared with the measurements of its own held-out rows."""
    n, k = 1500, 4
    src = ref.Measured(Blinn(), n, seed=3)
    res, _ = cross_validated_evaluate(src, SMALL, k=k, seed=1, images=())
    ss = src.samples()
    pred = np.full_like(ss.f, np.nan)
    for test in fold_rows(n, k, seed=1):
        train = np.setdiff1d(np.arange(n), test)
        model = SMALL.fit(TrainingSource(subset(ss, train), src), seed=1)
        pred[test] = model.eval(ss.wi[test], ss.wo[test])
    mine = ref.rel_rms(pred, ss.f)
    assert mine > 0.01
    assert res["validation"]["float"]["rel_rms"] == pytest.approx(mine, rel=1e-9)
    assert res["validation"]["float"]["max_rel"] == pytest.approx(np.max(np.abs(pred / ss.f - 1)), rel=1e-9)


def test_venus_scene_failures_other_than_unavailability_raise(monkeypatch):
    """The optional Venus image is skipped with a note only when it cannot be made here
    (no extra, no adapter, no mesh); any other failure is a bug and propagates."""
    from brdfactor.errors import MissingDependencyError, UnknownChoiceError
    from brdfactor.render import gpu

    evaluation = importlib.import_module("brdfactor.evaluation.evaluate")

    def venus(exc):
        def f():
            raise exc
        monkeypatch.setattr(evaluation, "_GBUFFERS", {})  # gbuffer() caches per process
        monkeypatch.setattr(gpu, "ensure_runtime_dir", f)
        return evaluation.gbuffer("venus", 8)

    monkeypatch.setattr(gpu, "available", lambda: True)
    gb, note = venus(MissingDependencyError("wgpu is needed"))
    assert gb is None and "MissingDependencyError" in note
    gb, note = venus(gpu.GPUUnavailableError("no adapter"))
    assert gb is None and "GPUUnavailableError" in note
    gb, note = venus(UnknownChoiceError("unknown mesh 'venus'"))  # no Venus in the shared data
    assert gb is None and "venus" in note
    with pytest.raises(ValueError, match="a bug"):
        venus(ValueError("a bug"))
    with pytest.raises(ZeroDivisionError):
        venus(ZeroDivisionError())
