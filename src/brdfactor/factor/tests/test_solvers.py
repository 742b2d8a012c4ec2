"""The solvers: fast, qmr (the paper's path) and lsmr reach the same minimiser;
diagnostics; the streamed Gram equals the explicit one; the float32 path."""
import numpy as np
import pytest

from brdfactor.directions import sample_pairs
from brdfactor.errors import SpecError
from brdfactor.factor.fit import fit
from brdfactor.factor.smoothness import Regulariser
from brdfactor.factor.solvers import SOLVERS, SolveResult, get_solver
from brdfactor.factor.solvers import fast, qmr
from brdfactor.factor.system import Problem, Samples, normal_equations, observed_unknowns, rows_matrix, taps
from brdfactor.testing import TOL

from ._fitdata import Blinn, planted, rel_rms


def _data(n=6000, seed=0, mask=False):
    wi, wo = sample_pairs(n, seed=seed)
    f = Blinn().eval(wi, wo)
    c = np.ones((n, 3))
    if mask:
        c[::5, 0] = 0.0
        c[1::9, 2] = 0.0
    return Samples(wi, wo, np.log(f), c)


def _reg(lam, data):
    return lambda p: Regulariser(p, lam, float(np.mean(data.weight_total)))


@pytest.mark.parametrize("mask", [False, True])
def test_solvers_agree(mask):
    prob = Problem.make("pqp", "parabolic", 8)
    data = _data(mask=mask)
    wi, wo = sample_pairs(4000, seed=3)
    X = {}
    for name in sorted(SOLVERS):
        X[name], res = get_solver(name).solve(prob, data, _reg(0.1, data))
        assert isinstance(res, SolveResult) and res.all_converged, (name, res.to_dict())
        assert len(res.iterations) == 3 and res.time_s > 0
    # same log-space solution, hence the same product
    for name in ("qmr", "lsmr"):
        d = np.abs(X[name] - X["fast"]).max()
        assert d <= TOL["solver_agree"], (name, d)


def test_solvers_agree_through_fit():
    out = {s: fit(Blinn(), resolution=8, samples=5000, solver=s, progress=False, validation=0)
           for s in ("fast", "qmr", "lsmr")}
    wi, wo = sample_pairs(3000, seed=5)
    ref = out["fast"].eval(wi, wo)
    for s in ("qmr", "lsmr"):
        assert rel_rms(out[s].eval(wi, wo), ref) <= TOL["solver_agree"]


def test_streamed_gram_equals_explicit_rows():
    prob = Problem.make("pqr", "concentric", [6, 5, 4])
    data = _data(3000, mask=True)
    ne = normal_equations(prob, data, chunk=700)
    idx, w = taps(prob, data.wi, data.wo)
    A = rows_matrix(idx, w, prob.n_unknowns)
    for ch in range(3):
        c = data.c[:, ch]
        G = (A.T @ A.multiply(c[:, None]).tocsr()).toarray()
        np.testing.assert_allclose(ne.gram(ch), G, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(ne.r[:, ch], A.T @ (c * data.b[:, ch]), rtol=1e-12, atol=1e-9)


def test_taps_are_the_models_lookups():
    """The rows use exactly the renderer's bilinear lookups: exp of a row applied to
    log texels of a constant-per-lookup texture reproduces FactoredBRDF.eval."""
    truth = planted(8, layout="pqp")
    prob = Problem.make("pqp", truth.maps, 8)
    wi, wo = sample_pairs(500, seed=1)
    idx, w = taps(prob, wi, wo)
    flat = np.vstack([t.reshape(-1, 3) for t in truth.textures])
    F = len(prob.layout.factors)
    interp = np.einsum("kn,knc->knc", w, flat[idx]).reshape(F, 4, -1, 3).sum(axis=1)
    np.testing.assert_allclose(truth.alpha * interp.prod(axis=0), truth.eval(wi, wo), rtol=1e-12)


def test_float32_factor_with_refinement(monkeypatch):
    prob = Problem.make("pqp", "parabolic", 8)
    data = _data()
    X64, r64 = fast.solve(prob, data, _reg(0.1, data))
    monkeypatch.setattr(fast, "DENSE64_MAX", 10)
    X32, r32 = fast.solve(prob, data, _reg(0.1, data))
    assert r32.info["factor_dtype"] == "float32" and r64.info["factor_dtype"] == "float64"
    assert r32.all_converged and max(r32.iterations) > 1
    np.testing.assert_allclose(X32, X64, atol=1e-8)


def test_pcg_block_solves_spd():
    rng = np.random.default_rng(0)
    M = rng.standard_normal((40, 40))
    H = M @ M.T + 40 * np.eye(40)
    B = rng.standard_normal((40, 3))
    X, its, res = fast.pcg_block(lambda X: H @ X, B, lambda R: R / np.diag(H)[:, None], np.zeros((40, 3)),
                                 1e-12, 200)
    np.testing.assert_allclose(H @ X, B, atol=1e-9)
    assert np.all(res <= 1e-12) and np.all(its > 1)


def test_qmr_multiresolution_levels_and_guess():
    prob = Problem.make("pqp", "parabolic", 16)
    levels = qmr.levels(prob)
    assert [lv.sizes[0] for lv in levels] == [(4, 4), (8, 8), (16, 16)]
    data = _data(4000)
    X, res = qmr.solve(prob, data, _reg(0.1, data))
    assert len(res.info["levels"]) == 3 and res.all_converged
    # the upsampled coarse solution is a better start than zero
    Xc, _ = qmr.solve(levels[1], data, _reg(0.1, data), x0=None, multires=False)
    up = qmr.upsample(levels[1], prob, Xc)
    assert np.linalg.norm(up - X) < np.linalg.norm(X)


def test_unknown_solver_lists_choices():
    with pytest.raises(SpecError, match="valid choices: fast, lsmr, qmr"):
        get_solver("cg")


def test_numpy_fallback_of_the_compiled_scatter(monkeypatch):
    """The streamed Gram uses scipy's compiled scatter-adds when they pass a self-check;
    the pure-numpy path (other scipy versions) must give the same normal equations."""
    import brdfactor.factor.system as system

    prob = Problem.make("pqp", "parabolic", 6)
    data = _data(2500, mask=True)
    fast = normal_equations(prob, data, chunk=600)
    monkeypatch.setattr(system, "_st", None)
    slow = normal_equations(prob, data, chunk=600)
    for ch in range(3):
        np.testing.assert_allclose(fast.gram(ch), slow.gram(ch), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast.r, slow.r, rtol=1e-12, atol=1e-12)



class _Counter:
    """The part of a tqdm bar that solvers use."""

    n = 0

    def update(self, k=1):
        self.n += k

    def set_postfix_str(self, text):
        self.postfix = text


@pytest.mark.parametrize("mask", [False, True])
def test_every_registered_solver_keeps_the_contract(mask):
    """Each registered Solver advances its progress bar exactly to progress_total and
    reports the unknowns the data reach — the same set for every solver, the one
    definition of system.observed_unknowns (here some texels lie beyond the data)."""
    prob = Problem.make("pqp", "parabolic", 8)
    data = _data(n=3000, mask=mask)
    keep = data.wi[:, 2] > 0.3  # no light near the horizon: rim texels of p see little data
    data = data.subset(np.flatnonzero(keep))
    expect = observed_unknowns(normal_equations(prob, data))
    assert not expect.all()
    for name in SOLVERS:
        solver = SOLVERS[name]
        bar = _Counter()
        _, res = solver.solve(prob, data, _reg(0.1, data), tol=1e-10, progress=bar)
        assert bar.n == solver.progress_total(prob, data), name
        assert res.observed is not None and np.array_equal(res.observed, expect), name
        assert solver.description
