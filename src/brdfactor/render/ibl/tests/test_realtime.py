"""Real-time environment lighting on the CPU twin: the exact identities (white stays white,
power is kept, rotating the environment is rotating the scene), the directional albedo
from the factors, the anisotropy of the satin, and the error against Monte Carlo."""
from __future__ import annotations

import numpy as np
import pytest

from brdfactor.errors import InputError, UnknownChoiceError
from brdfactor.factor.layout import Layout
from brdfactor.factor.model import FactoredBRDF
from brdfactor.render.envmaps import EnvMap, get_envmap, rotation_y, uv_to_direction
from brdfactor.render.envmaps.builtin import SUN_DIRECTION
from brdfactor.render.ibl import integrate_until, sh
from brdfactor.render.ibl.compare import image_figures
from brdfactor.render.ibl.fis import FIS_TAPS, MAX_TAPS, FISTable, fis_gather, fit_fis_table
from brdfactor.render.ibl.lights import extract_key_lights, median_cut
from brdfactor.render.ibl.lobefit import fit_view_table
from brdfactor.render.ibl.lobes import hemisphere_quadrature, view_directions
from brdfactor.render.ibl.montecarlo import shading_points
from brdfactor.render.ibl.fis import merge_groups
from brdfactor.render.ibl.prefilter import (BASE_ROWS, EXPONENTS, convolve, filter_rows, lookup,
                                           phong_kernel, phong_stack, resample)
from brdfactor.render.ibl.realtime import check_rows
from brdfactor.render.ibl.realtime import prepare_environment, shade_environment
from brdfactor.render.ibl.tables import FIS_TAP_CHOICES, PROBE_TOLERANCE_DB, fit_env_table, probe_environment
from brdfactor.render.reference import raytrace_sphere_gbuffer
from brdfactor.render.scene import Camera, GBuffer
from brdfactor.testing import TOL

from .support import TOL_IBL, heavy_tailed_model



def _lambertian(albedo: float) -> FactoredBRDF:
    return FactoredBRDF([np.ones((8, 8, 3))] * 2, alpha=albedo / np.pi, interpolation="linear")


def test_white_stays_white_through_the_prefilter():
    white = np.ones((32, 64, 3))
    for n in (1.0, 16.0, 1024.0):
        np.testing.assert_allclose(convolve(white, phong_kernel(n)), 1.0, atol=TOL["env_exact"])
    coeffs = sh.project(white)
    n = np.random.default_rng(0).normal(size=(50, 3))
    np.testing.assert_allclose(sh.irradiance(coeffs, n / np.linalg.norm(n, axis=1, keepdims=True)), np.pi,
                               rtol=TOL["env_exact"])


def test_more_rows_keep_the_default_layers_and_resolve_the_sharp_ones():
    r"""A stack of more rows filters each layer at the rows its lobe needs: the broad layers are
    the default stack's, grown; white stays white; and a sharp layer's answer for a small disc
    light, :math:`P_n(\mathbf d) = L\,(1 - \cos^{n+1}\rho)` at the disc's centre (the
    normalised clamped cosine integrated over a cap of radius ρ), is approached as the rows grow."""
    assert [filter_rows(1.0 / np.sqrt(n), 64) for n in EXPONENTS] == [64] * len(EXPONENTS)
    assert [filter_rows(1.0 / np.sqrt(n), BASE_ROWS) for n in EXPONENTS] == [BASE_ROWS] * len(EXPONENTS)
    rows = [filter_rows(1.0 / np.sqrt(n), 512) for n in EXPONENTS]
    assert rows[:9] == [BASE_ROWS] * 9 and rows[9:] == [256, 256, 512, 512, 512, 512]
    white = phong_stack(np.ones((256, 512, 3)))
    np.testing.assert_allclose(white, 1.0, atol=10 * TOL["env_exact"] + 1e-6)   # float32 layers
    # a disc of radius ρ = 0.5° on the equator, rasterised at 2048 rows with 8 x 8 sub-samples
    rho, n, h = np.radians(0.5), 2.0 ** 12, 2048
    pix = np.zeros((h, 2 * h, 3))
    i0, i1, j0, j1 = h // 2 - 12, h // 2 + 12, h - 12, h + 12   # the texels around (θ, φ) = (90°, 180°)
    s = (np.arange(8) + 0.5) / 8
    ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
    v = (ii[..., None, None] + s[:, None]) / h
    u = (jj[..., None, None] + s[None, :]) / (2 * h)
    d = uv_to_direction(*np.broadcast_arrays(u, v))
    centre = uv_to_direction(np.array(0.5), np.array(0.5))
    pix[i0:i1, j0:j1] = ((d @ centre) >= np.cos(rho)).mean(axis=(2, 3))[..., None]
    exact = 1.0 - np.cos(rho) ** (n + 1)
    errors = []
    for rows in (128, 256, 512):
        layers = phong_stack(resample(EnvMap(pix.astype(np.float32)), rows), exponents=[n])
        assert layers.shape == (1, rows, 2 * rows, 3)
        errors.append(abs(lookup(layers[0], centre[None])[0, 0] / exact - 1.0))
    print("disc, n = 2^12: relative error at 128 / 256 / 512 rows", [f"{e:.3f}" for e in errors])
    assert errors[0] > errors[1] > errors[2] and errors[2] < TOL_IBL["sharp_layer_rel"]
    with pytest.raises(InputError, match="power of two"):
        check_rows(100)
    with pytest.raises(InputError, match="power of two"):
        check_rows(2048)
    assert check_rows(256) == 256


def test_fis_taps_merge_less_on_finer_rows():
    """Taps are merged when they read the same texels: finer rows separate more of them."""
    t = fit_fis_table(heavy_tailed_model(), 128, merge=0)
    h, omega = t.read()[:2]
    coarse, fine = (len(merge_groups(h, omega, 1.0, rows)) for rows in (64, 1024))
    assert coarse < fine <= h.shape[0]


def test_resampling_keeps_the_power():
    env = get_envmap("sky")
    small = resample(env, 64)
    mean = EnvMap(small.astype(np.float32)).mean_radiance()
    np.testing.assert_allclose(mean, env.mean_radiance(), rtol=1e-6)  # float32 pixels


def test_sh_irradiance_is_exact_for_a_band_2_environment():
    """Ramamoorthi & Hanrahan's nine coefficients hold all of an environment of band <= 2."""
    env = get_envmap("white?height=128")
    d = env.directions()
    pix = (1.0 + 0.5 * d[..., 1:2] + 0.3 * d[..., 0:1] + 0.4 * (d[..., 0:1] ** 2 - d[..., 2:3] ** 2)) * [1.0, 0.8, 0.6]
    env = EnvMap(pix.astype(np.float32))
    n = np.random.default_rng(1).normal(size=(40, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    got = sh.irradiance(sh.project(env.pixels), n)
    np.testing.assert_allclose(got, env.irradiance(n), rtol=TOL["env_sh_band2"])


def test_key_lights_take_the_sun_and_keep_the_power():
    env = get_envmap("sky")
    residual, lights = extract_key_lights(env)
    assert len(lights) == 1
    d, rgb = lights[0]
    assert np.degrees(np.arccos(np.clip(d @ SUN_DIRECTION, -1, 1))) < 0.5
    total = residual.mean_radiance() * 4 * np.pi + rgb
    np.testing.assert_allclose(total, env.mean_radiance() * 4 * np.pi, rtol=TOL["env_power"])
    assert extract_key_lights(get_envmap("white"))[1] == []          # nothing compact and bright
    lights = median_cut(env, 64)
    assert 48 <= len(lights) <= 64      # fewer where a region shrank to one texel of the sun
    np.testing.assert_allclose(sum(li.intensity for li in lights), env.mean_radiance() * 4 * np.pi,
                               rtol=TOL["env_exact"])


@pytest.mark.parametrize("which", ["satin", "isotropic"])
def test_directional_albedo_from_the_factors(which, request):
    """The table's albedo ∫ f cos dωi (its quadrature) against a finer, independent one."""
    model = request.getfixturevalue(which)
    table = fit_view_table(model, res=8)
    wo, _ = view_directions(8)
    pick = np.arange(0, 64, 5)
    z = 1.0 - (np.arange(256) + 0.5) / 256
    phi = 2 * np.pi * (np.arange(512) + 0.5) / 512
    zz, pp = np.meshgrid(z, phi, indexing="ij")
    s = np.sqrt(1 - zz * zz)
    wi = np.stack([s * np.cos(pp), s * np.sin(pp), zz], -1).reshape(-1, 3)
    for k in pick:
        f = model.eval(wi, np.broadcast_to(wo[k], wi.shape), check=False)
        ref = (f * wi[:, 2:3]).sum(0) * 2 * np.pi / wi.shape[0]
        got = table.albedo.reshape(-1, 3)[k]
        np.testing.assert_allclose(got, ref, rtol=TOL["env_albedo"])
    np.testing.assert_allclose(table.diffuse + table.specular, table.albedo, rtol=TOL["env_exact"])


def _half_vector_albedo(model, wo: np.ndarray) -> np.ndarray:
    """∫ f cos dωi for one view, as an integral over the half vector h (ωi = 2(ωo·h)h − ωo,
    dωi = 4(ωo·h) dωh) on a fine polar grid: 2,000 rings (edges ∝ (k/K)², 0.02 µrad at the
    centre) x 512 cells over the hemisphere of h."""
    edges = (np.pi / 2) * (np.arange(2001) / 2000) ** 2
    th, ph = 0.5 * (edges[:-1] + edges[1:]), 2 * np.pi * (np.arange(512) + 0.5) / 512
    tt, pp = np.meshgrid(th, ph, indexing="ij")
    h = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1).reshape(-1, 3)
    d_h = np.repeat(2 * np.pi * (np.cos(edges[:-1]) - np.cos(edges[1:])) / 512, 512)
    oh = h @ wo
    wi = 2 * oh[:, None] * h - wo
    ok = (oh > 0) & (wi[:, 2] > 0)
    f = model.eval(wi[ok], np.broadcast_to(wo, wi[ok].shape), check=False)
    return (f * (wi[ok, 2] * 4 * oh[ok] * d_h[ok])[:, None]).sum(0)


def test_the_albedo_of_a_sharp_lobe_is_resolved():
    """A 0.3°-wide highlight (GGX, α = 0.005, the width 1-D maps fit on metals) falls between the
    points of the hemisphere grid: the table's quadrature refines a cap about the specular
    direction, and its albedo agrees with a much finer quadrature over the half vector at
    every view, grazing ones included (the plain 64² grid is off by far more)."""
    from brdfactor.registry import open_source
    model = open_source("ggx:alpha=0.005,f0=1/1/1")
    table = fit_view_table(model, res=8)
    wo, _ = view_directions(8)
    wi, d_omega = hemisphere_quadrature(64)
    worst_grid = 0.0
    for k in range(0, 64, 3):
        ref = _half_vector_albedo(model, wo[k])
        np.testing.assert_allclose(table.albedo.reshape(-1, 3)[k], ref, rtol=TOL["env_albedo"])
        grid = (model.eval(wi, np.broadcast_to(wo[k], wi.shape), check=False) * wi[:, 2:3]).sum(0) * d_omega
        worst_grid = max(worst_grid, float(np.max(np.abs(grid / ref - 1))))
    assert worst_grid > 10 * TOL["env_albedo"]


def test_fis_taps_integrate_the_directional_albedo():
    """Under a white environment the FIS estimate is the taps' quadrature of ∫ f cos dωi: with
    the model's own h density it converges to the albedo (256 taps, the most), and the default
    32 taps are within a few percent at every view."""
    model = heavy_tailed_model()
    white = prepare_environment("white?height=64", height=32)
    wo = view_directions(8)[0][::5]
    frames = tuple(np.tile(e, (len(wo), 1)) for e in np.eye(3))
    ref = np.array([_half_vector_albedo(model, w) for w in wo])
    for taps, tol in ((MAX_TAPS, TOL["env_fis_albedo"]), (FIS_TAPS, TOL["env_fis_albedo_default"])):
        got = fis_gather(white, fit_fis_table(model, taps), frames, wo, model)
        print(f"{taps} taps: worst relative error {np.max(np.abs(got / ref - 1)):.4f}")
        np.testing.assert_allclose(got, ref, rtol=tol)


def test_merged_fis_taps_read_what_their_members_read():
    """Taps that read the same texels are merged: far fewer taps where a sharp core holds the
    lobe's energy, some in broad tails (merged below the top layer), the same image either way
    (the probe's discs, its views in random frames); merge=0 keeps every tap of the pattern."""
    probe = prepare_environment(probe_environment())
    wo = view_directions(8)[0]
    q, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(wo.shape[0], 3, 3)))
    frames = (q[:, :, 0], np.cross(q[:, :, 2], q[:, :, 0]), q[:, :, 2])
    for floor, share in ((1e-6, TOL["env_fis_merged_share"]), (1e-4, 1.0)):   # core / tails hold the energy
        model = heavy_tailed_model(floor=floor)
        whole, merged = fit_fis_table(model, 128, merge=0), fit_fis_table(model, 128)
        assert whole.taps == whole.pattern == merged.pattern == 128
        assert merged.taps <= share * 128 and merged.taps < 128
        # a merged tap covers its members' solid angle: the taps still partition the pattern's
        np.testing.assert_allclose(np.exp2(merged.log2_omega).sum(), np.exp2(whole.log2_omega).sum(), rtol=1e-9)
        a, b = (fis_gather(probe, t, frames, wo, model) for t in (whole, merged))
        k = 1.0 / a.mean()
        db = -10 * np.log10(np.mean((k * a / (1 + k * a) - k * b / (1 + k * b)) ** 2))
        print(f"floor {floor:g}: {merged.taps} of 128 taps after merging; merged against whole: {db:.1f} dB")
        assert db >= TOL["env_fis_merge_db"]


def test_auto_lighting_method_takes_what_errs_less_on_the_probe(isotropic, satin):
    """FIS for the heavy-tailed sharp lobe, the lobe table for the satin's broad anisotropic
    one; the probe scores that decided are kept; explicit methods are obeyed; no h factor, no FIS."""
    sharp = fit_env_table(heavy_tailed_model())
    best = max(sharp.probe.values())
    assert isinstance(sharp, FISTable) and sharp.probe["lobe"] < best - PROBE_TOLERANCE_DB
    assert sharp.pattern == max(FIS_TAP_CHOICES) and sharp.taps <= sharp.pattern
    broad = fit_env_table(satin)
    assert broad.method == "lobe" and broad.probe["lobe"] >= max(broad.probe.values()) - PROBE_TOLERANCE_DB
    assert fit_env_table(heavy_tailed_model(), method="lobe").method == "lobe"
    assert fit_env_table(isotropic, method="fis").method == "fis"
    no_h = FactoredBRDF([np.ones((8, 8, 3))], 0.2, Layout("pp", (("wi", 0), ("wo", 0)), ("p",)))
    dark_h = FactoredBRDF([np.ones((8, 8, 3)), np.zeros((8, 8, 3))], 0.3, interpolation="linear")
    for model in (no_h, dark_h):
        assert fit_env_table(model).method == "lobe"
        with pytest.raises(InputError, match="half-vector"):
            fit_env_table(model, method="fis")
    with pytest.raises(UnknownChoiceError, match="auto, fis, lobe"):
        fit_env_table(isotropic, method="sampled")


def test_auto_choice_rule_fis_takes_the_most_taps(monkeypatch):
    """The rule on given probe scores: the lobe table within the tolerance of the best; else FIS
    with the most taps, whatever the probe says of the counts (FIS is consistent; the probe's
    reference cannot rank close counts)."""
    from brdfactor.render.ibl import tables

    def choice(scores):
        monkeypatch.setattr(tables, "probe_scores", lambda material, candidates: dict(scores))
        t = tables.fit_env_table(heavy_tailed_model())
        return "lobe" if t.method == "lobe" else f"fis{t.pattern}"

    tol = tables.PROBE_TOLERANCE_DB
    assert choice({"lobe": 30.0, "fis32": 31.0, "fis64": 30.0 + 0.9 * tol, "fis128": 30.9}) == "lobe"
    assert choice({"lobe": 20.0, "fis32": 25.0, "fis64": 25.0, "fis128": 25.0}) == "fis128"
    assert choice({"lobe": 20.0, "fis32": 30.0, "fis64": 25.0, "fis128": 24.0}) == "fis128"
    assert choice({"lobe": 30.0 - 1.1 * tol, "fis32": 30.0, "fis64": 20.0, "fis128": 20.0}) == "fis128"


@pytest.mark.slow
def test_fis_holds_a_heavy_tailed_lobe_that_the_lobe_table_cannot():
    """Against Monte Carlo of the same model under sky: the lobe table blurs the 0.3° core
    and loses the tails; FIS meets the real-time target, well ahead of it."""
    model = heavy_tailed_model()
    cam = Camera(width=32, height=32)
    gb = raytrace_sphere_gbuffer(cam)
    ref = integrate_until(gb, cam, "sky", model, target=0.02, max_spp=4096)
    sky = prepare_environment("sky")
    got = {}
    for method in ("lobe", "fis"):
        img = shade_environment(gb, cam, model, sky, fit_env_table(model, method=method))
        got[method] = image_figures(ref.radiance, img, gb.mask, stderr=ref.stderr)["psnr"]
    print(f"real-time vs Monte Carlo: {got}")
    assert got["fis"] >= TOL["env_realtime_mc_psnr"]
    assert got["fis"] >= got["lobe"] + TOL["env_fis_gain_db"]


def test_white_furnace_on_the_cpu_twin(isotropic):
    """A white environment: a Lambertian returns its albedo, any material its directional albedo."""
    cam = Camera(width=24, height=24)
    gb = raytrace_sphere_gbuffer(cam)
    light = prepare_environment("white?height=64", height=32)
    assert light.sources == []
    img = shade_environment(gb, cam, _lambertian(0.6), light, fit_view_table(_lambertian(0.6), res=4))
    np.testing.assert_allclose(img[gb.mask], 0.6, rtol=TOL["env_furnace_gpu"])
    table = fit_view_table(isotropic, res=8)
    img = shade_environment(gb, cam, isotropic, light, table)
    _, _, wo = shading_points(gb, cam)
    np.testing.assert_allclose(img[gb.mask], table.lookup(wo)["a"] + table.lookup(wo)["s"], rtol=TOL["env_exact"])


def test_rotating_the_environment_is_rotating_the_object(isotropic):
    """Env turned by φ, camera fixed == env fixed, sphere and camera turned by -φ (CPU twin, float64)."""
    phi = 37.0
    cam = Camera(eye=np.array([0.3, 0.4, 3.0]), width=24, height=24)
    r = rotation_y(-phi)
    cam_r = Camera(eye=r @ cam.eye, target=r @ cam.target, width=24, height=24)
    base = prepare_environment("sky")
    table = fit_view_table(isotropic, res=8)
    a = shade_environment(raytrace_sphere_gbuffer(cam), cam, isotropic, base.rotated(phi), table)
    b = shade_environment(raytrace_sphere_gbuffer(cam_r), cam_r, isotropic, base, table)
    assert np.abs(a).max() > 0
    np.testing.assert_allclose(a, b, atol=1e-7 * np.abs(a).max())


def _quadrature_image(gb, cam, env, model, n: int = 48) -> np.ndarray:
    idx, (t, b, nrm), wo = shading_points(gb, cam)
    wi, d_omega = hemisphere_quadrature(n)
    out = np.zeros((gb.mask.size, 3))
    for k in range(idx.size):
        f = model.eval(wi, np.broadcast_to(wo[k], wi.shape), check=False)
        w = wi[:, :1] * t[k] + wi[:, 1:2] * b[k] + wi[:, 2:3] * nrm[k]
        out[idx[k]] = (f * env.radiance(w) * (wi[:, 2] * d_omega)[:, None]).sum(0)
    return out.reshape(gb.mask.shape + (3,))


@pytest.mark.slow
def test_the_satin_stays_anisotropic(satin):
    """Turning the tangents by 90° changes the satin's image under broad softboxes; the real-time
    image changes the same way as the exact one (correlation of the differences), with 1 and 4 taps."""
    cam = Camera(width=20, height=20)
    gb = raytrace_sphere_gbuffer(cam)
    turned = GBuffer(gb.position, gb.normal, np.cross(gb.normal, gb.tangent).astype(np.float32), gb.mask)
    env = get_envmap("studio?height=64")
    light = prepare_environment(env, height=64)
    ref = _quadrature_image(gb, cam, env, satin) - _quadrature_image(turned, cam, env, satin)
    m = gb.mask
    assert np.linalg.norm(ref[m]) > 0.1 * np.linalg.norm(_quadrature_image(gb, cam, env, satin)[m])
    for taps in (1, 4):
        table = fit_view_table(satin, taps=taps)
        got = shade_environment(gb, cam, satin, light, table) - shade_environment(turned, cam, satin, light, table)
        corr = np.corrcoef(got[m].ravel(), ref[m].ravel())[0, 1]
        print(f"taps {taps}: anisotropy signal {np.linalg.norm(got[m]) / np.linalg.norm(ref[m]):.2f} of the exact, "
              f"correlation {corr:.3f}")
        assert corr >= TOL["env_anisotropy_corr"]


@pytest.mark.slow
def test_realtime_matches_monte_carlo_of_the_same_model(satin):
    cam = Camera(width=32, height=32)
    gb = raytrace_sphere_gbuffer(cam)
    ref = integrate_until(gb, cam, "sky", satin, target=0.02, max_spp=4096)
    img = shade_environment(gb, cam, satin, prepare_environment("sky"), fit_view_table(satin))
    fig = image_figures(ref.radiance, img, gb.mask, stderr=ref.stderr)
    print(f"real-time vs Monte Carlo: {fig}")
    assert fig["psnr"] >= TOL["env_realtime_mc_psnr"]
