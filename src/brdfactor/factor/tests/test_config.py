"""FitConfig validates itself once; fit(source, config, **overrides) keeps keyword calls;
the FitReport is what .bfac files store, typed."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import brdfactor
from brdfactor.errors import BRDFactorError, InputError
from brdfactor.factor.config import FitConfig, cli_options
from brdfactor.factor.fit import fit
from brdfactor.factor.io import load
from brdfactor.factor.layouts import LAYOUTS
from brdfactor.factor.report import FitReport
from brdfactor.factor.solvers import SOLVERS


@pytest.mark.parametrize("bad", [
    {"layout": "pqx"}, {"map": "spherical"}, {"map": "parabolic:shrink=2"}, {"resolution": 0},
    {"resolution": [8, "x"]}, {"resolution": 100000}, {"lam": -1}, {"lam": "big"}, {"solver": "cg"},
    {"samples": 0}, {"samples": -5}, {"weights": "area"}, {"cv": 1}, {"seed": -1}, {"seed": 1.5},
    {"invalid": "drop"}, {"validation": -1}, {"refine": -3}, {"tol": 0}, {"lam_grid": []},
    {"interpolation": "cubic"}, {"refine": 1, "interpolation": "log"},
])
def test_bad_options_are_refused_with_a_clear_error(bad):
    with pytest.raises(BRDFactorError) as exc:
        FitConfig(**bad)
    assert str(exc.value)  # one line a user can act on
    assert "Traceback" not in str(exc.value)


def test_unknown_registry_names_list_the_valid_ones():
    with pytest.raises(BRDFactorError, match="valid choices: " + ", ".join(sorted(LAYOUTS.choices))):
        FitConfig(layout="nope")
    with pytest.raises(BRDFactorError, match="valid choices: " + ", ".join(sorted(SOLVERS.choices))):
        FitConfig(solver="nope")


def test_config_is_frozen_and_replace_revalidates():
    cfg = FitConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.lam = 1.0
    assert cfg.replace(lam=0.5).lam == 0.5 and cfg.lam == 0.1
    with pytest.raises(InputError):
        cfg.replace(lam=-1)


def test_interpolation_default_follows_refine():
    assert FitConfig().model_interpolation == "log"
    assert FitConfig(refine=2).model_interpolation == "linear"
    assert FitConfig(interpolation="linear").model_interpolation == "linear"


def test_config_and_keywords_give_the_same_fit():
    src = brdfactor.open_source("ggx:alpha=0.4")
    kw = dict(layout="pqr", resolution=6, samples=3000, validation=0, seed=4, lam=0.2)
    a = fit(src, progress=False, **kw)
    b = fit(src, FitConfig(**kw), progress=False)
    c = fit(src, FitConfig(layout="pqr", resolution=6, lam=0.2), samples=3000, validation=0, seed=4,
            progress=False)
    for other in (b, c):
        assert np.array_equal(a.alpha, other.alpha)
        assert all(np.array_equal(x, y) for x, y in zip(a.textures, other.textures))


def test_specs_are_resolved_at_the_edge():
    with pytest.raises(InputError, match="open_source"):
        fit("satin", samples=100, progress=False)
    fac = brdfactor.fit("lambert", resolution=4, samples=500, validation=0, progress=False)
    assert fac.report.source == "lambert"


def test_report_is_typed_and_survives_the_file(tmp_path):
    src = brdfactor.open_source("lambert:albedo=0.5/0.4/0.3")
    fac = fit(src, resolution=4, samples=800, validation=200, seed=1, progress=False)
    r = fac.report
    assert isinstance(r, FitReport)
    assert list(fac.meta)[:len(FitReport.META_KEYS)] == list(FitReport.META_KEYS)
    assert r.samples == 800 and r.origin == "random pairs" and r.lam == 0.1 and r.solver == "fast"
    assert r.times["total_s"] >= r.times["solve_s"] >= 0
    back = load(fac.save(tmp_path / "l.bfac")).report
    assert back is not None and back.samples == r.samples and back.layout == r.layout
    assert back.errors["validation"]["float"]["rel_rms"] == pytest.approx(r.errors["validation"]["float"]["rel_rms"])


def test_models_not_made_by_a_fit_have_no_report():
    fac = brdfactor.FactoredBRDF([np.ones((2, 2, 3))] * 2, [1, 1, 1], interpolation="log")
    assert fac.report is None


def test_every_cli_option_is_a_config_field_with_help():
    names = {f.name for f, _ in cli_options()}
    assert {"layout", "map", "resolution", "lam", "solver", "weights", "seed", "refine", "interpolation"} <= names
    assert all(meta["help"] for _, meta in cli_options())
