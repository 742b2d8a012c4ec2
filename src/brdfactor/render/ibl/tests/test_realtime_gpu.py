"""Real-time environment lighting on the GPU (lavapipe counts): the white furnace, the GPU
against its CPU twin (the same tables), rotation, point lights combined, every variant."""
from __future__ import annotations

import numpy as np
import pytest

from brdfactor.factor.model import FactoredBRDF
from brdfactor.render.envmaps import rotation_y
from brdfactor.render.ibl.fis import FIS_VIEW_RES
from brdfactor.render.ibl.ggx import GGXMaterial
from brdfactor.render.ibl.montecarlo import shading_points
from brdfactor.render.ibl.realtime import prepare_environment, shade_environment
from brdfactor.render.ibl.sh import irradiance
from brdfactor.render.materials import LambertMaterial
from brdfactor.render.mesh import Mesh
from brdfactor.render.metrics import psnr
from brdfactor.render.scene import Light, auto_exposure, tonemap
from brdfactor.testing import TOL

from ...tests.scenes import camera, gpu_or_skip, uv_sphere
from .support import heavy_tailed_model

pytestmark = pytest.mark.gpu


@pytest.fixture(scope="module")
def renderer():
    gpu_or_skip()
    from brdfactor.render.renderer import Renderer

    return Renderer(hdr_format="rgba32float")


@pytest.fixture(scope="module")
def sky():
    return prepare_environment("sky")


def _front(renderer, mesh, cam):
    """``(G-buffer, mask of the pixels whose shading normal faces the camera)``: the others are
    0 by the horizon rule (silhouette pixels of an interpolated normal)."""
    gb = renderer.gbuffer(mesh, cam)
    m = np.zeros(gb.mask.size, bool)
    m[shading_points(gb, cam)[0]] = True
    return gb, m.reshape(gb.mask.shape)


def _display_psnr(ref_hdr, test_hdr, mask) -> float:
    e = auto_exposure(ref_hdr, mask)
    return psnr(tonemap(ref_hdr, e), tonemap(test_hdr, e), mask)


def test_white_furnace(renderer):
    """Under radiance 1 a Lambertian, and its factored twin, return exactly their albedo."""
    white = prepare_environment("white?height=64", height=32)
    mesh, cam = uv_sphere(32, 16), camera(48)
    factored = FactoredBRDF([np.ones((8, 8, 3))] * 2, alpha=np.array([0.6, 0.5, 0.4]) / np.pi)
    _, front = _front(renderer, mesh, cam)
    for mat in (LambertMaterial([0.6, 0.5, 0.4]), factored):
        res = renderer.render(mesh, mat, cam, [], env=white)
        np.testing.assert_allclose(res.hdr[front], np.broadcast_to([0.6, 0.5, 0.4], res.hdr[front].shape),
                                   rtol=TOL["env_furnace_gpu"])


@pytest.mark.parametrize("taps, diffuse", [(1, "sh"), (4, "layer")])
@pytest.mark.parametrize("which", ["satin", "isotropic"])
def test_gpu_matches_its_cpu_twin(renderer, sky, which, taps, diffuse, request):
    from brdfactor.render.renderer import Renderer

    model = request.getfixturevalue(which)
    r = Renderer(hdr_format="rgba32float", device=renderer.device, env_taps=taps, env_diffuse=diffuse,
                 env_method="lobe")
    mesh, cam = uv_sphere(), camera(96)
    res = r.render(mesh, model, cam, [], env=sky)
    gb = r.gbuffer(mesh, cam)
    table = r.env_binder().table(model)[0]
    assert table.taps == taps and table.planar == (which == "isotropic" and taps == 1)
    cpu = shade_environment(gb, cam, model, sky, table, diffuse=diffuse, quantize=model.storage_8bit)
    got = _display_psnr(cpu, res.hdr, gb.mask)
    print(f"{which} taps {taps} {diffuse}: GPU vs CPU {got:.1f} dB")
    assert got >= TOL["gpu_cpu_psnr"]


def test_fis_on_the_gpu_matches_its_cpu_twin(renderer, sky):
    """A lobe sharper than the lobe table holds gets the FIS taps by default; the GPU's taps
    (tabulated weights and layer lookups) agree with the CPU twin's."""
    model = heavy_tailed_model()
    mesh, cam = uv_sphere(), camera(96)
    res = renderer.render(mesh, model, cam, [], env=sky)
    table = renderer.env_binder().table(model)[0]
    assert table.method == "fis"
    gb = renderer.gbuffer(mesh, cam)
    cpu = shade_environment(gb, cam, model, sky, table, quantize=model.storage_8bit)
    got = _display_psnr(cpu, res.hdr, gb.mask)
    print(f"FIS: GPU vs CPU {got:.1f} dB")
    assert got >= TOL["gpu_cpu_psnr"]
    assert renderer.env_binder().nbytes(model, sky)["fis_taps"] == table.nbytes == 8 * table.taps * (1 + FIS_VIEW_RES ** 2)


def test_a_stack_of_more_rows_on_the_gpu_matches_its_cpu_twin(renderer):
    """``env_rows``: the GPU reads the finer layers (and the taps merged for them) as the CPU twin does."""
    from brdfactor.render.renderer import Renderer

    r = Renderer(hdr_format="rgba32float", device=renderer.device, env_rows=256)
    sky = r.lighting("sky")
    assert sky.stack.shape[1:3] == (256, 512)
    model = heavy_tailed_model()
    mesh, cam = uv_sphere(), camera(96)
    res = r.render(mesh, model, cam, [], env=sky)
    table = r.env_binder().table(model)[0]
    gb = r.gbuffer(mesh, cam)
    cpu = shade_environment(gb, cam, model, sky, table, quantize=model.storage_8bit)
    got = _display_psnr(cpu, res.hdr, gb.mask)
    print(f"256 rows, {table.method}: GPU vs CPU {got:.1f} dB")
    assert got >= TOL["gpu_cpu_psnr"]


def _turned(mesh: Mesh, degrees: float) -> Mesh:
    r = rotation_y(degrees).astype(np.float32)
    return Mesh(mesh.positions @ r.T, mesh.normals @ r.T, mesh.tangents @ r.T, mesh.faces, name=mesh.name)


def test_rotating_the_environment_is_rotating_the_object(renderer, isotropic, sky):
    """Env turned by φ == sphere and camera turned by -φ (φ a multiple of the sphere's 7.5° segments)."""
    phi = 30.0
    mesh, cam = uv_sphere(48, 24), camera(96)
    r = rotation_y(-phi)
    cam_r = camera(96, eye=r @ cam.eye)
    a = renderer.render(mesh, isotropic, cam, [], env=sky.rotated(phi))
    b = renderer.render(_turned(mesh, -phi), isotropic, cam_r, [], env=sky)
    m = a.mask & b.mask
    assert m.sum() > 0.95 * a.mask.sum()
    assert _display_psnr(a.hdr, b.hdr, m) >= TOL["gpu_cpu_psnr"]


def test_point_lights_add_to_the_environment(renderer, satin, sky):
    mesh, cam = uv_sphere(32, 16), camera(64)
    lights = [Light("point", [1.5, 2.0, 2.5], [6.0, 5.0, 4.0])]
    both = renderer.render(mesh, satin, cam, lights, env=sky).hdr
    env = renderer.render(mesh, satin, cam, [], env=sky).hdr
    alone = renderer.render(mesh, satin, cam, lights).hdr
    np.testing.assert_allclose(both, env + alone, rtol=1e-5, atol=1e-5 * both.max())


def test_ggx_and_lambert_environment_paths(renderer, sky):
    """The baselines of the bench render and agree with their closed forms where there is one."""
    mesh, cam = uv_sphere(32, 16), camera(64)
    res = renderer.render(mesh, LambertMaterial([0.8, 0.8, 0.8]), cam, [], env=sky.rotated(20))
    gb, front = _front(renderer, mesh, cam)
    n = gb.normal[front].astype(np.float64)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    lam = 0.8 / np.pi * irradiance(sky.sh, n @ rotation_y(-20.0).T)
    lit = [li for li in sky.rotated(20).lights()]
    for li in lit:
        lam += 0.8 / np.pi * li.intensity * np.maximum(n @ li.position, 0.0)[:, None]
    np.testing.assert_allclose(res.hdr[front], lam, rtol=1e-3, atol=1e-4 * lam.max())
    ggx = renderer.render(mesh, GGXMaterial(roughness=0.4), cam, [], env=sky).hdr
    assert np.isfinite(ggx).all() and ggx[gb.mask].min() >= 0 and ggx[gb.mask].mean() > 0
    nbytes = renderer.env_binder().nbytes(GGXMaterial(), sky)
    assert nbytes["dfg"] > 0 and nbytes["stack"] > 0
