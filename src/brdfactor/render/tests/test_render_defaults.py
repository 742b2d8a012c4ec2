"""Good defaults of the rendering commands: ``--camera auto`` frames any mesh (aspect
ratio included), ``--exposure auto`` exposes dark and bright materials alike; explicit
cameras and exposures render exactly as before."""
from __future__ import annotations

import numpy as np
import pytest

from brdfactor.cli.main import main
from brdfactor.cli.render import parse_camera
from brdfactor.render.meshes import get_mesh
from brdfactor.render.reference import raytrace_sphere_gbuffer, shade_gbuffer
from brdfactor.render.scene import Light, auto_exposure, fit_camera, tonemap
from brdfactor.testing import shared_root, unavailable


def read_png(p):
    from PIL import Image

    return np.asarray(Image.open(p))


def _projected_extent(cam, points):
    """Normalised device x, y of *points* (all must be in front of the camera)."""
    p = np.c_[points, np.ones(len(points))]
    clip = p @ (cam.projection_matrix() @ cam.view_matrix()).T
    assert (clip[:, 3] > 0).all()
    return clip[:, 0] / clip[:, 3], clip[:, 1] / clip[:, 3]


def _venus():
    if not (shared_root() / "meshes" / "venus.obj").is_file():
        unavailable("the shared Venus mesh is absent")
    return get_mesh("venus")


@pytest.mark.parametrize("size", [(640, 512), (512, 640), (300, 300)])
def test_fit_camera_frames_the_mesh_tightly(size):
    for mesh in (get_mesh("sphere"), get_mesh("teapot"), get_mesh("knot")):
        cam = fit_camera(mesh.positions, *size)
        x, y = _projected_extent(cam, mesh.positions)
        assert np.abs(x).max() <= 1 and np.abs(y).max() <= 1            # all inside
        span = max((x.max() - x.min()) / 2, (y.max() - y.min()) / 2)
        assert span > 0.88                                              # and filling it
        assert abs(x.max() + x.min()) < 0.05 and abs(y.max() + y.min()) < 0.05   # centred


def test_auto_camera_sphere_coverage_cpu():
    """The ray-traced sphere under --camera auto covers > 45 % of a 640x512 frame."""
    cam = parse_camera("auto", 640, 512, get_mesh("sphere"))
    gb = raytrace_sphere_gbuffer(cam)
    assert gb.mask.mean() > 0.45
    assert not gb.mask[0].any() and not gb.mask[:, 0].any()            # not cut off


def test_auto_camera_venus_extent():
    venus = _venus()
    cam = parse_camera("auto", 640, 512, venus)
    x, y = _projected_extent(cam, venus.positions)
    assert (y.max() - y.min()) / 2 > 0.88 and np.abs(y).max() <= 1     # a statue fills the height


@pytest.mark.gpu
def test_auto_camera_coverage_gpu(tmp_path):
    from .scenes import gpu_or_skip

    gpu_or_skip()
    venus = _venus()
    for spec, mesh, least in (("venus", venus, 0.11), ("sphere", get_mesh("sphere"), 0.45)):
        out = tmp_path / f"{spec}.png"
        assert main(["render", "lambert", "--mesh", spec, "--size", "640x512", "-o", str(out)]) == 0
        covered = read_png(out).max(axis=2) > 0
        assert covered.mean() > least, (spec, covered.mean())
        rows = np.flatnonzero(covered.any(axis=1))
        assert (rows[-1] - rows[0] + 1) / 512 > 0.85                     # fills the height
    # the old fixed camera covered ~9 % of the frame with the Venus
    old = tmp_path / "old.png"
    assert main(["render", "lambert", "--mesh", "venus", "--size", "640x512", "--camera", "20,15,3.2,40",
                 "-o", str(old)]) == 0
    assert (read_png(old).max(axis=2) > 0).mean() < 0.11


@pytest.mark.parametrize("albedo", ["0.12/0.015/0.02", "0.03/0.004/0.006"])
def test_auto_exposure_dark_material_is_not_black(tmp_path, albedo):
    """A garnet-red-like dark material: auto exposure lifts it to a visible level,
    where exposure 1 leaves it nearly black."""
    auto, fixed = tmp_path / "auto.png", tmp_path / "fixed.png"
    base = ["render", f"lambert:albedo={albedo}", "--cpu", "--size", "64x48"]
    assert main(base + ["-o", str(auto)]) == 0
    assert main(base + ["--exposure", "1", "-o", str(fixed)]) == 0
    a, f = read_png(auto), read_png(fixed)
    m = a.max(axis=2) > 0
    assert np.median(a[m].max(axis=1)) > 120 and np.percentile(a[m].max(axis=1), 99) < 250
    assert np.median(f[m].max(axis=1)) < np.median(a[m].max(axis=1)) - 30


def test_auto_exposure_bright_material_is_not_saturated(tmp_path):
    out = tmp_path / "bright.png"
    assert main(["render", "lambert:albedo=0.95", "--cpu", "--size", "64x48", "--light", "dir:0,0.5,1:40",
                 "--tonemap", "clamp", "-o", str(out)]) == 0
    a = read_png(out)
    m = a.max(axis=2) > 0
    assert (a[m].max(axis=1) >= 255).mean() < 0.05
    assert np.median(a[m].max(axis=1)) > 120


def test_auto_exposure_function():
    hdr = np.zeros((4, 4, 3))
    mask = np.zeros((4, 4), bool)
    assert auto_exposure(hdr, mask) == 1.0                                # nothing covered
    mask[1:3, 1:3] = True
    hdr[mask] = [0.5, 0.1, 0.1]
    assert auto_exposure(hdr, mask) == pytest.approx(2.0)                 # 0.5 -> 1 (Reinhard)
    hdr[0, 0] = np.inf                                                    # not covered: ignored
    assert auto_exposure(hdr, mask, "clamp") == pytest.approx(1.6)


def test_explicit_camera_and_exposure_render_as_before(tmp_path):
    """With --camera and --exposure given, the image is the one the renderer always made."""
    out = tmp_path / "x.png"
    assert main(["render", "lambert:albedo=0.5", "--cpu", "--size", "40x30", "--camera", "20,15,3.2,40",
                 "--exposure", "1.5", "--light", "dir:-1,1,0.7:3", "-o", str(out)]) == 0
    cam = parse_camera("20,15,3.2,40", 40, 30)
    assert cam.near == 0.01 and cam.far == 100.0
    from brdfactor.registry import open_source

    gb = raytrace_sphere_gbuffer(cam)
    _, srgb = shade_gbuffer(gb, cam, [Light("directional", [-1, 1, 0.7], [3, 3, 3])],
                            open_source("lambert:albedo=0.5"), 1.5)
    from brdfactor.render.images import to_uint8

    np.testing.assert_array_equal(read_png(out), to_uint8(srgb))
    np.testing.assert_array_equal(srgb, tonemap(shade_gbuffer(gb, cam, [Light("directional", [-1, 1, 0.7], [3, 3, 3])],
                                                              open_source("lambert:albedo=0.5"))[0], 1.5))
