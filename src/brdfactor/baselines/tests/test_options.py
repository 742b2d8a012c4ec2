"""SeparableOptions (validated once, shared by the fits), the registries and Baseline.seeded."""
import numpy as np
import pytest

from brdfactor.base.registry import Registry
from brdfactor.baselines import (BASELINES, PARAMS, Parameterisation, SeparableOptions, fit_kautz_mccool,
                                 fit_lawrence, get_baseline, get_param)
from brdfactor.baselines.lawrence2004 import NMF_SOLVERS, _hals_step, _initial_factors, _mu_step, _objective
from brdfactor.baselines.matrix import build_matrix, sample_matrix
from brdfactor.baselines.options import FIELDS
from brdfactor.errors import BRDFactorError, InputError, SpecError
from brdfactor.factor.maps import HemisphereMap

from ._common import GlossyTest


def test_defaults_are_resolved_once():
    o = SeparableOptions()
    assert isinstance(o.param, Parameterisation) and o.param.name == "wiwo"
    assert isinstance(o.map, HemisphereMap)
    assert (o.terms, o.resolution, o.invalid_pairs, o.solver, o.iters, o.tol, o.seed) == \
        (1, 32, "fill", "mu", None, None, 0)
    with pytest.raises(AttributeError):  # frozen
        o.terms = 2
    p = o.replace(terms=3.0, resolution=np.int64(12), cosine=1, tol=0)
    assert (p.terms, p.resolution, p.cosine, p.tol) == (3, 12, True, 0.0)
    assert type(p.terms) is int and type(p.resolution) is int and type(p.tol) is float
    assert p.replace(map=p.map).map is p.map  # already resolved: kept as it is


@pytest.mark.parametrize("change, option", [
    ({"terms": 0}, "terms"), ({"terms": 1.5}, "terms"), ({"terms": True}, "terms"),
    ({"resolution": 1}, "resolution"), ({"resolution": "32"}, "resolution"),
    ({"param": "hd"}, "parameterisation"), ({"map": "cube"}, "map"),
    ({"cosine": "yes"}, "cosine"), ({"solid_angle": 2}, "solid_angle"), ({"relative": None}, "relative"),
    ({"invalid_pairs": "drop"}, "invalid_pairs"), ({"solver": "als"}, "NMF solver"),
    ({"iters": -1}, "iters"), ({"tol": -1e-3}, "tol"), ({"tol": float("nan")}, "tol"),
    ({"seed": "x"}, "seed"),
])
def test_bad_values_are_named(change, option):
    with pytest.raises(BRDFactorError, match=option):
        SeparableOptions(**change)
    with pytest.raises(BRDFactorError, match=option):  # also through a fit's keywords
        fit_lawrence(GlossyTest(), resolution=4, **change) if option != "resolution" else \
            fit_lawrence(GlossyTest(), **change)


def test_unknown_and_foreign_options_are_refused():
    with pytest.raises(InputError, match="unknown separable option.*colour"):
        SeparableOptions().replace(colour=1)
    # the SVD takes no NMF solver or seed: refused by name, with the valid ones
    with pytest.raises(InputError, match="fit_kautz_mccool: unknown option.*seed, solver.*valid: terms"):
        fit_kautz_mccool(GlossyTest(), solver="hals", seed=1)
    with pytest.raises(InputError, match="sample_matrix: unknown option.*terms"):
        sample_matrix(GlossyTest(), "wiwo", "parabolic", 4, terms=2)
    with pytest.raises(InputError, match="SeparableOptions"):
        fit_lawrence(GlossyTest(), {"terms": 2})
    assert set(FIELDS) >= {"terms", "param", "map", "resolution", "cosine", "solid_angle", "relative",
                           "invalid_pairs", "solver", "iters", "tol", "seed"}


def test_options_object_equals_keywords():
    src = GlossyTest()
    opts = SeparableOptions(terms=2, param="viewhalf", resolution=8, cosine=True, solver="hals",
                            iters=30, seed=4)
    a = fit_lawrence(src, opts)
    b = fit_lawrence(src, terms=2, param="viewhalf", resolution=8, cosine=True, solver="hals",
                     iters=30, seed=4)
    c = fit_lawrence(src, opts.replace(terms=1), terms=2)  # keywords override the object
    for m in (b, c):
        np.testing.assert_array_equal(a.g, m.g)
        np.testing.assert_array_equal(a.h, m.h)
    # the SVD reads the same object, ignoring the NMF fields
    s1 = fit_kautz_mccool(src, opts, method="svd")
    s2 = fit_kautz_mccool(src, terms=2, param="viewhalf", resolution=8, cosine=True)
    np.testing.assert_array_equal(s1.g, s2.g)
    assert s1.meta["terms"] == 2 and s1.meta["cosine"] is True


def test_build_matrix_is_sample_matrix():
    src = GlossyTest()
    opts = SeparableOptions(param="halfdiff", resolution=8, solid_angle=True, relative=True)
    a = build_matrix(src, opts)
    b = sample_matrix(src, "halfdiff", "parabolic", 8, solid_angle=True, relative=True)
    np.testing.assert_array_equal(a.F, b.F)
    np.testing.assert_array_equal(a.W, b.W)
    assert a.counts == b.counts and list(a.counts) == list(b.counts)
    # a v map of its own
    c = build_matrix(src, opts, res_v=6)
    assert c.F.shape[1] == a.F.shape[1] and c.F.shape[2] < a.F.shape[2]


@pytest.mark.parametrize("step", [_mu_step, _hals_step])
def test_nmf_steps_decrease_the_objective_in_place(step):
    mat = sample_matrix(GlossyTest(), "wiwo", "parabolic", 6, invalid_pairs="mask")
    F, W = mat.F, mat.W
    G, H = _initial_factors(F, W, 2, 0)
    G0, H0 = _initial_factors(F, W, 2, 0)
    np.testing.assert_array_equal(G, G0)  # seeded
    objs = [_objective(F, W, G, H)]
    for _ in range(5):
        step(F, W, W * F, G, H)
        objs.append(_objective(F, W, G, H))
    assert np.all(np.diff(np.array(objs), axis=0) <= 1e-12 * objs[0])
    assert G.min() >= 0 and H.min() >= 0 and not np.array_equal(G, G0)
    assert NMF_SOLVERS == ("mu", "hals")


def test_registries_and_seeded():
    assert isinstance(BASELINES, Registry) and isinstance(PARAMS, Registry)
    assert BASELINES.choices == ("kautz1999-svd", "kautz1999-normalized", "lawrence2004-nmf")
    assert set(PARAMS.choices) == {"wiwo", "halfdiff", "halfdiff-rus", "viewhalf"}
    assert "lawrence2004-nmf: K-term" in BASELINES.help() and "viewhalf: u = wo" in PARAMS.help()
    with pytest.raises(SpecError, match="unknown baseline 'pca'; valid choices: kautz1999-normalized"):
        BASELINES["pca"]
    assert get_param(PARAMS["halfdiff"]) is PARAMS["halfdiff"]
    assert get_baseline(BASELINES["kautz1999-svd"]) is BASELINES["kautz1999-svd"]
    assert [b.name for b in BASELINES.values() if b.seeded] == ["lawrence2004-nmf"]
    # a seeded baseline's seed changes the fit; the others take none
    src = GlossyTest()
    nmf = get_baseline("lawrence2004-nmf")
    a, b = (nmf.fit(src, terms=2, resolution=6, iters=20, seed=s) for s in (0, 1))
    assert not np.array_equal(a.g, b.g)
    with pytest.raises(InputError, match="seed"):
        get_baseline("kautz1999-svd").fit(src, resolution=6, seed=0)
