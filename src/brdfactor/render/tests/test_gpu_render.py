"""The wgpu renderer against independent CPU shading of the G-buffer it rasterised.

The CPU side (``scenes.cpu_shade``) evaluates ``FactoredBRDF.eval(..., quantize=8|16)``
and ``scene.tonemap`` in float64 on the read-back G-buffer: if the generated shader
is the model, the images agree to ≥ TOL["gpu_cpu_psnr"] dB.
"""
import numpy as np
import pytest

from brdfactor.factor import MAPS, FactoredBRDF, get_layout
from brdfactor.factor.layouts import LAYOUTS
from brdfactor.render.scene import Light, tonemap
from brdfactor.testing import TOL

from .scenes import camera, cpu_shade, gpu_or_skip, psnr, map_texture, smooth_texture, some_lights, uv_sphere

pytestmark = pytest.mark.gpu

ALBEDO = np.array([0.8, 0.5, 0.2])


@pytest.fixture(scope="module")
def renderer():
    gpu_or_skip()
    from brdfactor.render.renderer import Renderer

    return Renderer()


@pytest.fixture(scope="module")
def scene(renderer):
    mesh, cam = uv_sphere(), camera(128)
    return mesh, cam, renderer.gbuffer(mesh, cam)


def lambert_image(gb, cam, lights, albedo=ALBEDO, exposure=1.0):
    """Analytic Lambertian image: ρ/π · Σ I max(n·l, 0), from the G-buffer."""
    return cpu_shade(gb, lambda l, v: np.broadcast_to(albedo / np.pi, l.shape) * (v[:, 2:3] > 0),
                     cam, lights, exposure)[0]


def test_gbuffer_frame_is_orthonormal_and_covers_the_sphere(renderer, scene):
    mesh, cam, gb = scene
    m = gb.mask
    assert 0.2 < m.mean() < 0.9
    n, t = gb.normal[m], gb.tangent[m]
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1, atol=1e-5)
    assert np.abs(np.einsum("ij,ij->i", n, t)).max() < 1e-5
    # on a unit sphere the interpolated position lies (nearly) on the surface, and
    # the image is upright: the top row of the coverage is at +y
    r = np.linalg.norm(gb.position[m], axis=1)
    assert np.all((r > 0.98) & (r < 1.0001))
    rows = np.flatnonzero(m.any(axis=1))
    assert gb.position[rows[0], :, 1][m[rows[0]]].mean() > gb.position[rows[-1], :, 1][m[rows[-1]]].mean()
    assert np.all(gb.position[~m] == 0)


def test_factored_lambertian_matches_the_analytic_image(renderer, scene):
    from brdfactor.render.materials import LambertMaterial

    mesh, cam, gb = scene
    lights = some_lights(3)
    expect = lambert_image(gb, cam, lights)
    # the limit has teeth: an 8-bit image of the analytic Lambertian with a
    # TOL["gpu_lambert_albedo"] (1 %) albedo error scores below it
    wrong = lambert_image(gb, cam, lights, ALBEDO * (1 + TOL["gpu_lambert_albedo"]))
    assert psnr(np.round(255 * wrong) / 255, expect) < TOL["gpu_lambert_psnr"]
    fac = FactoredBRDF([np.ones((8, 8, 3)), np.ones((8, 8, 3))], ALBEDO / np.pi, "pqp", "parabolic")
    for mat in (fac, LambertMaterial(ALBEDO)):
        res = renderer.render(mesh, mat, cam, lights)
        assert np.array_equal(res.mask, gb.mask)
        assert psnr(res.image / 255.0, expect) >= TOL["gpu_lambert_psnr"]
        assert res.image[gb.mask].mean() > 20  # not black
        assert np.all(res.image[~gb.mask] == 0)
    # the HDR target holds the linear radiance the display colour came from
    np.testing.assert_allclose(tonemap(res.hdr), res.image / 255.0, atol=3e-3)


@pytest.mark.parametrize("layout", LAYOUTS.choices)
@pytest.mark.parametrize("map_name", MAPS.choices)
@pytest.mark.parametrize("texture_format", ["log8", "unorm8", "float16"])
def test_gpu_matches_cpu_shading_of_its_gbuffer(renderer, scene, layout, map_name, texture_format):
    mesh, cam, gb = scene
    n_tex = get_layout(layout).n_textures
    fac = FactoredBRDF([map_texture(map_name, 12 + 8 * k, k) for k in range(n_tex)], [3.0, 2.0, 1.5], layout, map_name,
                       interpolation="log" if texture_format == "log8" else "linear")
    lights = some_lights(3)
    res = renderer.render(mesh, fac, cam, lights, texture_format=texture_format)
    cpu, _ = cpu_shade(gb, lambda l, v: fac.eval(l, v, quantize=texture_format), cam, lights)
    assert res.image[gb.mask].std() > 5  # a textured, non-flat image
    assert psnr(res.image / 255.0, cpu, gb.mask) >= TOL["gpu_cpu_psnr"]


@pytest.mark.parametrize("texture_format", ["log8", "unorm8"])
def test_gpu_renders_kd_plus_a_sum_of_products_as_the_cpu_shades_it(renderer, scene, texture_format):
    """kd + α1·(polar product) + α2·(2-D hd product): the scene shader, through the material
    uniform (α per term, kd, log8 constants per term), against the CPU shading."""
    mesh, cam, gb = scene
    maps = ["polar", "polar_sqrt", "polar", "concentric", "parabolic"]
    fac = FactoredBRDF([map_texture(m, 10 + 4 * k, 40 + k) for k, m in enumerate(maps)],
                       [[1.5, 1.0, 0.8], [0.6, 0.9, 1.2]], "pqpd+hd", maps, kd=[0.05, 0.02, 0.08],
                       interpolation="log" if texture_format == "log8" else "linear")
    lights = some_lights(3)
    res = renderer.render(mesh, fac, cam, lights, texture_format=texture_format)
    cpu, _ = cpu_shade(gb, lambda l, v: fac.eval(l, v, quantize=texture_format), cam, lights)
    assert psnr(res.image / 255.0, cpu, gb.mask) >= TOL["gpu_cpu_psnr"]
    no_kd = FactoredBRDF(fac.textures, fac.alphas, fac.layout, fac.maps, interpolation=fac.interpolation)
    cpu0, _ = cpu_shade(gb, lambda l, v: no_kd.eval(l, v, quantize=texture_format), cam, lights)
    assert psnr(res.image / 255.0, cpu0, gb.mask) < TOL["gpu_cpu_psnr"] - 5  # kd is really there


def test_gpu_renders_the_nine_texture_model_of_fit_auto(renderer, scene):
    """kd + three polar pqpd products (9 textures, the most a material binds; ``fit --auto``'s
    usual choice on isotropic data), point lights and an environment, against the CPU."""
    from brdfactor.render.ibl.lobefit import fit_view_table
    from brdfactor.render.ibl.realtime import prepare_environment, shade_environment

    mesh, cam, gb = scene
    maps = ["polar", "polar_sqrt", "polar"] * 3
    fac = FactoredBRDF([map_texture(m, 20 + 4 * k, 50 + k) for k, m in enumerate(maps)],
                       [[1.5, 1.0, 0.8], [0.6, 0.9, 1.2], [0.3, 0.2, 0.4]], "pqpd+pqpd+pqpd", maps,
                       kd=[0.05, 0.02, 0.08], interpolation="log")
    lights = some_lights(3)
    res = renderer.render(mesh, fac, cam, lights, texture_format="log8")
    cpu, _ = cpu_shade(gb, lambda l, v: fac.eval(l, v, quantize="log8"), cam, lights)
    assert psnr(res.image / 255.0, cpu, gb.mask) >= TOL["gpu_cpu_psnr"]
    env = renderer.render(mesh, fac, cam, [], env="sky")
    twin = shade_environment(gb, cam, fac, prepare_environment("sky"), fit_view_table(fac), quantize="log8")
    scale = np.percentile(twin[gb.mask], 99)
    assert psnr(np.clip(env.hdr / scale, 0, 1), np.clip(twin / scale, 0, 1), gb.mask) >= TOL["gpu_cpu_psnr"]


def test_the_comparison_detects_a_transposed_texture(renderer, scene):
    """Negative control: the same test with s and t swapped on the CPU side fails."""
    mesh, cam, gb = scene
    p, q = smooth_texture(16, 1), smooth_texture(24, 2)
    fac = FactoredBRDF([p, q], [3.0, 2.0, 1.5], "pqp", "parabolic")
    wrong = FactoredBRDF([p.transpose(1, 0, 2), q.transpose(1, 0, 2)], [3.0, 2.0, 1.5], "pqp", "parabolic")
    lights = some_lights(3)
    res = renderer.render(mesh, fac, cam, lights, texture_format="float16")
    cpu, _ = cpu_shade(gb, lambda l, v: wrong.eval(l, v, quantize=16), cam, lights)
    assert psnr(res.image / 255.0, cpu, gb.mask) < TOL["gpu_cpu_psnr"] - 10


def test_eight_point_and_directional_lights(renderer, scene):
    mesh, cam, gb = scene
    fac = FactoredBRDF([smooth_texture(16, 3), smooth_texture(16, 4)], [1.0, 0.8, 0.6], "pqp", "concentric")
    lights = some_lights(8)
    assert {li.kind for li in lights} == {"point", "directional"}
    res = renderer.render(mesh, fac, cam, lights, texture_format="float16", exposure=0.7, operator="clamp")
    cpu, hdr = cpu_shade(gb, lambda l, v: fac.eval(l, v, quantize=16), cam, lights, 0.7, "clamp")
    assert psnr(res.image / 255.0, cpu, gb.mask) >= TOL["gpu_cpu_psnr"]
    # each light adds: the sum of single-light HDR renders is the 8-light render
    single = sum(renderer.render(mesh, fac, cam, [li], texture_format="float16").hdr for li in lights)
    np.testing.assert_allclose(single, res.hdr, rtol=5e-3, atol=1e-3)


def test_light_loop_specialised_to_the_count_renders_what_the_frames_count_renders(renderer, scene, monkeypatch):
    """Pipelines unrolled for 0..SPECIALISED_LIGHTS lights and the one that reads the count
    from the frame (more lights, or specialisation off) are the same shader."""
    from brdfactor.render import renderer as rmod
    mesh, cam, gb = scene
    fac = FactoredBRDF([smooth_texture(16, 3), smooth_texture(16, 4)], [1.0, 0.8, 0.6], "pqp", "concentric")
    many = some_lights(rmod.SPECIALISED_LIGHTS + 3)
    res = renderer.render(mesh, fac, cam, many, texture_format="float16")  # the frame's count
    cpu, _ = cpu_shade(gb, lambda l, v: fac.eval(l, v, quantize=16), cam, many)
    assert psnr(res.image / 255.0, cpu, gb.mask) >= TOL["gpu_cpu_psnr"]
    assert any(k[-2:] == ("lights", None) for k in renderer._pipelines)
    specialised = {n: renderer.render(mesh, fac, cam, many[:n], texture_format="float16").hdr for n in (0, 1, 3)}
    assert {("lights", n) for n in specialised} <= {k[-2:] for k in renderer._pipelines}
    monkeypatch.setattr(rmod, "SPECIALISED_LIGHTS", -1)
    dynamic = rmod.Renderer(device=renderer.device)
    for n, hdr in specialised.items():
        np.testing.assert_allclose(dynamic.render(mesh, fac, cam, many[:n], texture_format="float16").hdr, hdr,
                                   rtol=1e-3, atol=1e-6)
    assert not np.any(specialised[0])


def test_exposure_and_below_horizon_lights(renderer, scene):
    mesh, cam, gb = scene
    fac = FactoredBRDF([smooth_texture(8, 5), smooth_texture(8, 6)], 1.0, "pqp")
    behind = [Light("directional", -np.asarray(cam.eye), [5.0, 5.0, 5.0])]  # lights the far side only
    res = renderer.render(mesh, fac, cam, behind)
    lit = res.hdr[gb.mask].max(axis=1) > 0
    assert lit.mean() < 0.05  # only a sliver at the silhouette
    a = renderer.render(mesh, fac, cam, some_lights(2), exposure=0.25)
    b = renderer.render(mesh, fac, cam, some_lights(2), exposure=4.0)
    np.testing.assert_array_equal(a.hdr, b.hdr)
    assert b.image[gb.mask].mean() > a.image[gb.mask].mean() + 20


def test_tabulated_material(renderer, scene):
    from brdfactor.render.materials import TabulatedMaterial, tabulate

    mesh, cam, gb = scene
    lights = some_lights(3)
    const = TabulatedMaterial(np.broadcast_to(ALBEDO / np.pi, (8, 8, 16, 3)))
    res = renderer.render(mesh, const, cam, lights)
    assert psnr(res.image / 255.0, lambert_image(gb, cam, lights)) >= TOL["gpu_lambert_psnr"]
    # an isotropic, smooth factored BRDF (radially symmetric textures) tabulated coarsely
    y, x = np.mgrid[0:32, 0:32] / 31.0
    r2 = ((x - 0.5) ** 2 + (y - 0.5) ** 2)[..., None]
    p = 0.4 + 0.6 * np.exp(-2.0 * r2) * np.array([1.0, 0.9, 0.8])
    q = 0.1 + 0.9 * np.exp(-12.0 * r2) * np.array([1.0, 1.0, 0.9])
    iso = FactoredBRDF([p, q], [1.2, 1.0, 0.9], "pqp", "parabolic")
    table = tabulate(iso, (45, 45, 8))
    assert table.table.shape == (45, 45, 8, 3)
    res = renderer.render(mesh, table, cam, lights)
    cpu, _ = cpu_shade(gb, lambda l, v: iso.eval(l, v), cam, lights)
    assert psnr(res.image / 255.0, cpu, gb.mask) >= TOL["gpu_tabulated_psnr"]


def test_timing_api_and_msaa(renderer, scene):
    from brdfactor.render.renderer import Renderer

    mesh, cam, _ = scene
    fac = FactoredBRDF([smooth_texture(8, 5), smooth_texture(8, 6)], 1.0, "pqp")
    t = renderer.time_frames(mesh, fac, cam, some_lights(4), frames=3, warmup=1)
    assert t.shape == (3,) and np.all(t > 0)
    r4 = Renderer(msaa=4)
    a = r4.render(mesh, fac, cam, some_lights(2))
    b = renderer.render(mesh, fac, cam, some_lights(2))
    inner = b.mask & np.roll(b.mask, 1, 0) & np.roll(b.mask, -1, 0) & np.roll(b.mask, 1, 1) & np.roll(b.mask, -1, 1)
    assert np.abs(a.image.astype(int) - b.image)[inner].mean() < 1.0
    assert np.abs(a.image.astype(int) - b.image)[b.mask & ~inner].mean() > 0  # edges are smoothed


def test_gbuffer_after_a_lambert_render_and_resizing(scene):
    from brdfactor.render.materials import LambertMaterial
    from brdfactor.render.renderer import Renderer

    mesh, cam, gb = scene
    fresh = Renderer()
    small = camera(64)
    a = fresh.render(mesh, LambertMaterial(), small, some_lights(1))
    g_small = fresh.gbuffer(mesh, small)
    assert np.array_equal(a.mask, g_small.mask)
    g = fresh.gbuffer(mesh, cam)  # other size: targets re-made
    np.testing.assert_array_equal(g.normal, gb.normal)
    np.testing.assert_array_equal(g.mask, gb.mask)


def test_bad_inputs_are_reported(renderer, scene):
    from brdfactor.errors import InputError, SpecError
    from brdfactor.render.renderer import Renderer

    mesh, cam, _ = scene
    with pytest.raises(SpecError, match="texture format"):
        Renderer(texture_format="bc7")
    with pytest.raises(InputError, match="cannot render"):
        renderer.render(mesh, object(), cam, some_lights(1))
    with pytest.raises(InputError, match="exposure"):
        renderer.render(mesh, FactoredBRDF([np.ones((4, 4, 3))] * 2, 1.0), cam, some_lights(1), exposure=np.nan)
    # a separable baseline is not renderable here: the error says so (not "unknown format")
    from brdfactor.baselines.separable import SeparableBRDF
    sep = SeparableBRDF([np.ones((4, 4, 3))], [np.ones((4, 4, 3))])
    with pytest.raises(InputError, match="cannot render"):
        renderer.render(mesh, sep, cam, some_lights(1))
    # a format that cannot store the model is refused, naming the ones that can
    log = FactoredBRDF([np.ones((4, 4, 3))] * 2, 1.0, interpolation="log")
    with pytest.raises(InputError, match="log8 or float16"):
        renderer.render(mesh, log, cam, some_lights(1), texture_format="unorm8")


def test_default_texture_format_is_the_models_own(scene):
    """Renderer() stores each factored model in its own 8-bit format: log8 for a log model,
    unorm8 for a linear one — the same image as asking for that format."""
    from brdfactor.render.renderer import Renderer

    mesh, cam, _ = scene
    r = Renderer()
    lights = some_lights(2)
    for interp, fmt in (("log", "log8"), ("linear", "unorm8")):
        fac = FactoredBRDF([smooth_texture(12, 1), smooth_texture(16, 2)], [2.0, 1.5, 1.0], interpolation=interp)
        assert fac.storage_8bit == fmt
        np.testing.assert_array_equal(r.render(mesh, fac, cam, lights).image,
                                      r.render(mesh, fac, cam, lights, texture_format=fmt).image)


@pytest.mark.parametrize("layout", ["pqp", "hd"])
def test_gpu_matches_the_cpu_reference_module(renderer, scene, layout):
    """The second CPU path (render.reference.shade_gbuffer) agrees too."""
    from brdfactor.render.reference import shade_gbuffer

    mesh, cam, gb = scene
    fac = FactoredBRDF([smooth_texture(16, 7), smooth_texture(24, 8)], [2.0, 1.5, 1.0], layout, "parabolic")
    lights = some_lights(4)
    res = renderer.render(mesh, fac, cam, lights, exposure=1.3)
    hdr, srgb = shade_gbuffer(gb, cam, lights, fac, 1.3, "reinhard", quantize=8)
    assert psnr(res.image / 255.0, srgb, gb.mask) >= TOL["gpu_cpu_psnr"]
