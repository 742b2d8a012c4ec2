"""Fitting (McCool, Ang & Ahmad 2001): planted factors recovered, gauge, smoothness,
reciprocity, reproducibility, masks, bad input."""
import numpy as np
import pytest

from brdfactor.base.source import SampleSet
from brdfactor.directions import sample_pairs
from brdfactor.errors import FitError, SpecError
from brdfactor.factor.fit import build_model, fit
from brdfactor.factor.metrics import laplacian_energy
from brdfactor.factor.model import FactoredBRDF
from brdfactor.factor.system import Problem
from brdfactor.testing import TOL, shared_path

from ._fitdata import Blinn, LogModel, planted, rel_rms

FAST = dict(progress=False, validation=0)


def test_planted_log_model_is_recovered():
    """Data exactly in the surrogate's model class: the fit recovers the planted
    textures, so its product (as rendered) equals the planted one."""
    truth = planted(8)
    data = LogModel(truth)
    fac = fit(data, resolution=8, samples=30_000, lam=1e-7, **FAST)
    wi, wo = sample_pairs(20_000, seed=11)
    assert fac.interpolation == "log"  # the default: the model the linear system solves
    assert rel_rms(fac.eval(wi, wo), data.eval(wi, wo)) <= TOL["planted_fit"]
    # FactoredBRDF's log interpolation and the system's own rows agree (two code paths)
    geo = FactoredBRDF(truth.textures, truth.alpha, truth.layout, truth.maps, interpolation="log")
    np.testing.assert_allclose(geo.eval(wi, wo), data.eval(wi, wo), rtol=1e-12)
    # and its log8 storage is within the code step of it
    spans = [span for _, _, span in fac.log8()]
    err = np.abs(np.log(fac.eval(wi, wo, quantize="log8") / fac.eval(wi, wo)))
    assert err.max() <= (2 * spans[0] + spans[1]).max() / 510 + 1e-9
    # the textures themselves, up to the gauge (one scale per texture and channel),
    # on inner texels (those lookups reach)
    for t_fit, t_true in zip(fac.textures, truth.textures):
        inner = slice(1, 7)
        log_ratio = np.log(t_fit[inner, inner] / t_true[inner, inner])
        assert np.ptp(log_ratio, axis=(0, 1)).max() <= 1e-3


def test_planted_product_recovered_with_gauss_newton():
    """f = α p q p as the GPU evaluates it (product of bilinear *values*): the
    log-linear surrogate alone is biased; Gauss–Newton refinement removes it."""
    truth = planted(8, seed=3)
    wi, wo = sample_pairs(20_000, seed=12)
    plain = fit(truth, resolution=8, samples=30_000, lam=1e-7, interpolation="linear", **FAST)
    refined = fit(truth, resolution=8, samples=30_000, lam=1e-7, refine=3, **FAST)
    assert refined.interpolation == "linear"
    with pytest.raises(FitError, match="refine"):
        fit(truth, resolution=8, samples=3000, refine=1, interpolation="log", **FAST)
    e_plain = rel_rms(plain.eval(wi, wo), truth.eval(wi, wo))
    e_ref = rel_rms(refined.eval(wi, wo), truth.eval(wi, wo))
    assert e_ref <= TOL["planted_fit"]
    assert e_ref < 0.5 * e_plain


def _satin():
    from PIL import Image

    d = shared_path("shmedia-satin")
    p = np.asarray(Image.open(d / "satinp.png").convert("RGB"), dtype=np.float64) / 255
    q = np.asarray(Image.open(d / "satinq.png").convert("RGB"), dtype=np.float64) / 255
    alpha = np.loadtxt(d / "alpha")
    return FactoredBRDF([p, q], alpha, "pqp", "parabolic:shrink=0.875")


def test_satin_2001_maps_are_recovered():
    """The Waterloo database's satin (the 2001 method's own output) refitted at the
    same resolution and map reproduces itself."""
    satin = _satin()
    fac = fit(satin, resolution=32, samples=40_000, lam=1e-6, refine=2, **FAST)
    # judged at fresh directions against fresh evaluations of the database model, not by
    # the fit's own report
    wi, wo = sample_pairs(20_000, seed=13)
    assert rel_rms(fac.eval(wi, wo), satin.eval(wi, wo)) <= TOL["planted_fit"]


def test_gauge_is_fixed_and_the_product_unique():
    """Shifting log p by c and log q by -2c (pqp) changes neither the product nor
    the normalised model; the penalty weight of the gauge rows does not matter."""
    truth = planted(8)
    prob = Problem.make("pqp", "parabolic", 8)
    fac = fit(LogModel(truth), resolution=8, samples=10_000, lam=0.01, **FAST)
    X = np.vstack([np.log(t.reshape(-1, 3)) for t in fac.textures] + [np.log(fac.alpha)[None]])
    g = X.copy()
    g[:64] += 0.7
    g[64:128] -= 1.4
    obs = np.ones(prob.n_unknowns, dtype=bool)
    a, b = build_model(prob, X, obs), build_model(prob, g, obs)
    wi, wo = sample_pairs(2000, seed=1)
    np.testing.assert_allclose(a.eval(wi, wo), b.eval(wi, wo), rtol=1e-12)
    for ta, tb in zip(a.textures, b.textures):
        np.testing.assert_allclose(ta, tb, rtol=1e-12)

    from brdfactor.factor import smoothness
    orig = smoothness.Regulariser.__init__

    def big_mu(self, *args, **kw):
        orig(self, *args, **kw)
        self.mu *= 1e3

    fac2 = None
    try:
        smoothness.Regulariser.__init__ = big_mu
        fac2 = fit(LogModel(truth), resolution=8, samples=10_000, lam=0.01, **FAST)
    finally:
        smoothness.Regulariser.__init__ = orig
    np.testing.assert_allclose(fac2.eval(wi, wo), fac.eval(wi, wo), rtol=1e-8)


def test_fitted_pqp_is_reciprocal_and_textures_in_unit_interval():
    fac = fit(Blinn(), resolution=8, samples=20_000, **FAST)
    wi, wo = sample_pairs(3000, seed=4)
    np.testing.assert_allclose(fac.eval(wi, wo), fac.eval(wo, wi), rtol=TOL["reciprocity"])
    for t in fac.textures:
        assert t.max() == pytest.approx(1.0) and t.min() > 0
    assert np.all(fac.alpha > 0)


def test_larger_lambda_gives_smoother_maps():
    src = Blinn()
    energies = [laplacian_energy(fit(src, resolution=12, samples=20_000, lam=lam, **FAST))
                for lam in (1e-3, 1e-2, 1e-1, 1.0, 10.0)]
    assert all(a > b for a, b in zip(energies, energies[1:])), energies


def test_same_seed_same_bytes():
    a = fit(Blinn(), resolution=8, samples=5000, seed=7, **FAST)
    b = fit(Blinn(), resolution=8, samples=5000, seed=7, **FAST)
    c = fit(Blinn(), resolution=8, samples=5000, seed=8, **FAST)
    for ta, tb in zip(a.textures, b.textures):
        assert ta.tobytes() == tb.tobytes()
    assert a.alpha.tobytes() == b.alpha.tobytes()
    assert a.textures[0].tobytes() != c.textures[0].tobytes()


def _sampleset(n=8000, seed=0):
    wi, wo = sample_pairs(n, seed=seed)
    return SampleSet(wi, wo, Blinn().eval(wi, wo))


def test_per_channel_masks():
    """A value invalid in one channel drops out of that channel only: the red
    channel equals a fit without those samples, green and blue a fit with all."""
    ss = _sampleset()
    bad = np.zeros(len(ss), dtype=bool)
    bad[::7] = True
    f = ss.f.copy()
    f[bad, 0] = -1.0          # negative red: invalid in R only
    f[bad[::-1] & ~bad, 2] = np.nan  # some NaN blues
    masked = SampleSet(ss.wi, ss.wo, f)
    kw = dict(resolution=8, lam=0.0, **FAST)
    fm = fit(masked, **kw)
    counts = fm.meta["invalid_counts"]
    assert counts["negative"] == bad.sum() and counts["nan"] == (bad[::-1] & ~bad).sum()
    assert counts["invalid_per_channel"][1] == 0
    fm_all = fit(SampleSet(ss.wi[~bad], ss.wo[~bad], ss.f[~bad]), **kw)
    wi, wo = sample_pairs(3000, seed=9)
    np.testing.assert_allclose(fm.eval(wi, wo)[:, 0], fm_all.eval(wi, wo)[:, 0], rtol=1e-6)
    # the masked fit by a solver that weights rows per channel agrees
    fl = fit(masked, solver="lsmr", **kw)
    np.testing.assert_allclose(fm.eval(wi, wo), fl.eval(wi, wo), rtol=TOL["solver_agree"])


def test_floor_replaces_invalid_values():
    ss = _sampleset(4000)
    f = ss.f.copy()
    f[:100, 1] = 0.0
    fac = fit(SampleSet(ss.wi, ss.wo, f), resolution=8, invalid="floor", **FAST)
    c = fac.meta["invalid_counts"]
    assert c["floored"] == 100 and c["zero"] == 100
    assert c["floor"][1] == pytest.approx(1e-3 * np.median(f[100:, 1]))


def test_zeros_beside_a_lit_channel_are_fitted_dark():
    """A highlight whose red was clipped to 0 near its peak (as RGL's chm_mint): with
    invalid="dark" each such zero inside the dark region is fitted as DARK_REL x the pair's
    brightest channel, so the fit's red stays small there, where masking (the default) leaves it
    to smoothness, which carries the colour of the rim in; scattered zeros and negative values
    stay masked."""
    from brdfactor.factor.data import DARK_REL

    def peak(wi, wo):
        h = (wi + wo) / np.linalg.norm(wi + wo, axis=1, keepdims=True)
        return np.degrees(np.arccos(np.clip(h[:, 2], -1, 1))) < 12.0

    ss = _sampleset(30000)
    f = ss.f.copy()
    f[peak(ss.wi, ss.wo), 0] = 0.0
    f[:50, 1] = -1.0
    data = SampleSet(ss.wi, ss.wo, f)
    dark, masked = (fit(data, resolution=16, invalid=how, **FAST) for how in ("dark", "mask"))
    c = dark.meta["invalid_counts"]
    scattered = f.copy()
    scattered[1::13, 2] = 0.0   # clipped noise, zeros among positive blues: masked, not dark
    noisy = fit(SampleSet(ss.wi, ss.wo, scattered), resolution=8, invalid="dark", **FAST).meta["invalid_counts"]
    assert noisy["zero"] > c["zero"] and noisy["dark"] == c["dark"]
    zeros = np.count_nonzero(f == 0)   # one region: most are inside it (the rest, at its rim, masked)
    assert dark.meta["invalid"] == "dark" and TOL["dark_region_share"] * zeros <= c["dark"] <= zeros
    assert c["invalid_per_channel"][1] == 50                   # the negative greens: masked
    wi, wo = sample_pairs(40000, seed=3)
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=1, keepdims=True)
    core = np.degrees(np.arccos(np.clip(h[:, 2], -1, 1))) < 6.0
    red_share = {k: np.median(m.eval(wi[core], wo[core])[:, 0] / m.eval(wi[core], wo[core])[:, 1])
                 for k, m in (("dark", dark), ("mask", masked))}
    print(red_share, c["dark"], zeros)
    assert "dark" not in fit(data, resolution=8, **FAST).meta["invalid_counts"]   # mask: the default
    assert red_share["dark"] <= TOL["dark_share"] * DARK_REL
    assert red_share["mask"] >= TOL["dark_vs_mask"] * red_share["dark"]


@pytest.mark.parametrize("values, what", [
    (np.zeros((50, 3)), "no valid sample"),
    (np.full((50, 3), np.nan), "no valid sample"),
    (np.c_[np.ones(50), np.ones(50), -np.ones(50)], "channel B"),
])
def test_bad_input_raises_fit_error(values, what):
    wi, wo = sample_pairs(50, seed=0)
    with pytest.raises(FitError, match=what):
        fit(SampleSet(wi, wo, values), resolution=4, **FAST)


def test_empty_and_unknown_choices():
    e = np.zeros((0, 3))
    with pytest.raises(FitError, match="empty"):
        fit(SampleSet(e, e, e), resolution=4, **FAST)
    with pytest.raises(SpecError, match="valid choices: fast, lsmr, qmr"):
        fit(Blinn(), solver="cholmod", **FAST)
    with pytest.raises(SpecError, match="cosine"):
        fit(Blinn(), weights="area", **FAST)


def test_weights_options():
    ss = _sampleset(4000)
    ss.weight = np.linspace(1, 2, len(ss))
    a = fit(ss, resolution=8, weights="solid-angle", **FAST)
    assert a.meta["weights_how"] == "data"
    b = fit(Blinn(), resolution=8, samples=4000, weights="solid-angle", **FAST)
    assert b.meta["weights_how"].startswith("uniform pairs")
    m = fit(Blinn(), resolution=8, samples=4000, weights="solid-angle", pairs="mixed", **FAST)
    assert m.meta["weights_how"] == "the pairs' density (exact)" and m.meta["pairs"] == "mixed"
    s2 = _sampleset(4000)
    c = fit(s2, resolution=8, weights="solid-angle", **FAST)
    assert c.meta["weights_how"] == "8-NN estimate"
    d = fit(s2, resolution=8, weights="cosine", **FAST)
    wi, wo = sample_pairs(2000, seed=3)
    # cosine weighting trades grazing for frontal accuracy: different solution
    assert not np.allclose(d.eval(wi, wo), c.eval(wi, wo), rtol=1e-6)


def test_curet_leather_auto_lambda():
    from brdfactor.registry import open_source

    folder = shared_path("curet")
    src = open_source(f"{folder}#5")
    grid = (1e-3, 1e-1, 10.0)
    fac = fit(src, resolution=16, lam="auto", lam_grid=grid, cv=3, progress=False)
    for t in fac.textures:
        assert np.all(np.isfinite(t)) and t.min() > 0 and t.max() <= 1.0
    m = fac.meta
    assert m["samples"] == 205 and m["lam"] in grid
    scores = m["cv"]["log_rmse"]
    assert m["lam"] == m["cv"]["lams"][int(np.argmin(scores))]
    assert m["errors"]["validation"]["kind"].startswith("3-fold")
    assert np.isfinite(m["errors"]["validation"]["float"]["rel_rms"])


def test_meta_records_the_fit():
    fac = fit(Blinn(), resolution=[8, 6], samples=3000, progress=False, validation=2000)
    m = fac.meta
    assert m["resolutions"] == [[8, 8], [6, 6]] and m["samples"] == 3000 and m["solver"] == "fast"
    for key in ("fit", "validation"):
        for q in ("float", "8bit"):
            assert set(m["errors"][key][q]) >= {"rel_rms", "log_rmse", "cos_rmse", "max_rel"}
    assert m["solve"]["converged"] == [True, True, True]
    assert "solve_s" in m["times"]


class _IsoGrid(Blinn):
    """An isotropic 'measured' source whose measurements all have φh = 0 (like MERL)."""

    measured = True
    isotropic = True
    name = "iso-grid"

    def samples(self):
        from brdfactor.directions import from_rusinkiewicz
        rng = np.random.default_rng(0)
        n = 6000
        th, td, pd = rng.uniform(0, 1.4, n), rng.uniform(0, 1.4, n), rng.uniform(0, np.pi, n)
        wi, wo = from_rusinkiewicz(th, np.zeros(n), td, pd)
        up = (wi[:, 2] > 0.05) & (wo[:, 2] > 0.05)
        return SampleSet(wi[up], wo[up], self.eval(wi[up], wo[up]))


def test_isotropic_measurements_are_rotated_about_the_normal():
    """Measurements at φh = 0 only leave q unknown off one line; rotating each
    (value unchanged by isotropy) lets the fit generalise to all azimuths."""
    src = _IsoGrid()
    rot = fit(src, resolution=8, **FAST)
    fixed = fit(src, resolution=8, rotate=False, **FAST)
    assert rot.meta["rotation_copies"] >= 2 and fixed.meta["rotation_copies"] == 1
    wi, wo = sample_pairs(20_000, seed=21)
    keep = (wi[:, 2] > 0.05) & (wo[:, 2] > 0.05)
    wi, wo = wi[keep], wo[keep]
    f = src.eval(wi, wo)

    def log_rmse(fac):
        return float(np.sqrt(np.mean(np.log(fac.eval(wi, wo) / f) ** 2)))

    assert log_rmse(rot) < 0.7 * log_rmse(fixed), (log_rmse(rot), log_rmse(fixed))


def test_cross_validation_of_dense_data():
    fac = fit(Blinn(), resolution=8, samples=6000, cv=3, progress=False, validation=3000)
    at = fac.meta["cv"]["at_lam"]
    assert at["count"] > 0
    # held-out error is not below the error on the fitted samples (same model class)
    assert at["log_rmse"] >= 0.9 * fac.meta["errors"]["fit"]["float"]["log_rmse"]
