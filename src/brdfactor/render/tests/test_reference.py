"""CPU reference shading: closed forms, equivalent sources, frame conventions, the ray tracer."""
from __future__ import annotations

import numpy as np
import pytest

from brdfactor.base.source import BRDFSource
from brdfactor.factor.model import FactoredBRDF
from brdfactor.models.lambert import Lambert
from brdfactor.render.reference import camera_rays, raytrace_sphere_gbuffer, shade_gbuffer
from brdfactor.render.scene import Camera, GBuffer, Light, tonemap
from brdfactor.testing import TOL

LIGHTS = [Light("directional", [-0.6, 0.8, 0.9], [2.0, 1.5, 1.0]),
          Light("point", [1.5, 1.0, 2.0], [6.0, 6.0, 9.0]),
          Light("directional", [0.3, -0.2, -1.0], [1.0, 1.0, 1.0])]  # from behind: rim only


def cam(w=48, h=40, eye=(0.7, 0.5, 3.0), fov=40.0):
    return Camera(eye=np.array(eye, float), width=w, height=h, fov_y=fov)


class Anisotropic(BRDFSource):
    """A deliberately asymmetric test BRDF of the local coordinates (not physical)."""

    isotropic = False
    reciprocal = False

    def _eval(self, wi, wo):
        g = (1.2 + wi[:, 0]) * (1.0 + 0.5 * wo[:, 1]) * (0.5 + wi[:, 1] ** 2)
        return np.stack([g, 0.5 * g, 0.25 * g * (1 + wo[:, 0])], axis=1) / np.pi


class Rotated(BRDFSource):
    """S((l_y, -l_x, l_z), (v_y, -v_x, v_z)): the same BRDF with its tangent turned by 90°."""

    isotropic = False
    reciprocal = False

    def __init__(self, base):
        self.base = base

    def _eval(self, wi, wo):
        def r(w):
            return np.stack([w[:, 1], -w[:, 0], w[:, 2]], axis=1)

        return self.base.eval(r(wi), r(wo), check=False)


def test_raytraced_sphere_geometry():
    c = cam(64, 48)
    gb = raytrace_sphere_gbuffer(c, center=(0.1, 0.0, 0.0), radius=0.9)
    m = gb.mask
    p = gb.position[m].astype(float)
    assert np.abs(np.linalg.norm(p - [0.1, 0, 0], axis=1) - 0.9).max() < 1e-5
    np.testing.assert_allclose(gb.normal[m], (p - [0.1, 0, 0]) / 0.9, atol=1e-5)
    n, t = gb.normal[m].astype(float), gb.tangent[m].astype(float)
    assert np.abs(np.einsum("ij,ij->i", n, t)).max() < 1e-6
    # every hit faces the camera
    v = np.asarray(c.eye) - p
    assert (np.einsum("ij,ij->i", n, v) > 0).all()
    # the hit points project back to their pixel centres through the GPU's matrices
    clip = np.c_[p, np.ones(len(p))] @ (c.projection_matrix() @ c.view_matrix()).T
    ndc = clip[:, :2] / clip[:, 3:4]
    col = (ndc[:, 0] + 1) / 2 * c.width - 0.5
    row = (1 - ndc[:, 1]) / 2 * c.height - 0.5
    rr, cc = np.nonzero(m)
    np.testing.assert_allclose(col, cc, atol=1e-3)
    np.testing.assert_allclose(row, rr, atol=1e-3)


def test_rays_through_pixel_centres_are_unit():
    d = camera_rays(cam(5, 3))
    assert d.shape == (3, 5, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1, atol=1e-12)
    # the central pixel looks at the target
    c = cam(5, 3)
    f = (c.target - c.eye) / np.linalg.norm(c.target - c.eye)
    np.testing.assert_allclose(d[1, 2], f, atol=1e-12)


def test_lambert_matches_closed_form():
    c = cam()
    gb = raytrace_sphere_gbuffer(c)
    albedo = np.array([0.8, 0.5, 0.3])
    hdr, srgb = shade_gbuffer(gb, c, LIGHTS, Lambert(albedo=albedo), exposure=1.7)
    m = gb.mask
    p, n = gb.position[m].astype(float), gb.normal[m].astype(float)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    expect = np.zeros((len(p), 3))
    for li in LIGHTS:
        if li.kind == "point":
            d = li.position - p
            d2 = (d * d).sum(1)
            cos = np.maximum((d * n).sum(1) / np.sqrt(d2), 0)
            expect += li.intensity * (cos / d2)[:, None]
        else:
            expect += li.intensity * np.maximum(n @ li.position, 0)[:, None]
    expect *= albedo / np.pi
    np.testing.assert_allclose(hdr[m], expect, rtol=TOL["cpu_shading"], atol=1e-15)
    assert (hdr[~m] == 0).all()
    np.testing.assert_array_equal(srgb, tonemap(hdr, 1.7, "reinhard"))
    assert m.sum() > 0.3 * m.size and (~m).sum() > 0.2 * m.size


def test_factored_lambert_equals_lambert():
    c = cam()
    gb = raytrace_sphere_gbuffer(c)
    albedo = np.array([0.7, 0.6, 0.2])
    ones = np.ones((8, 8, 3))
    fac = FactoredBRDF([ones, ones], alpha=albedo / np.pi, layout="pqp", maps="parabolic")
    ref, _ = shade_gbuffer(gb, c, LIGHTS, Lambert(albedo=albedo))
    for q in (None, 8, 16):
        hdr, _ = shade_gbuffer(gb, c, LIGHTS, fac, quantize=q)
        np.testing.assert_allclose(hdr, ref, rtol=TOL["cpu_shading"], atol=1e-15)


def test_tangent_frame_convention():
    """Turning the G-buffer tangent to the bitangent b = n × t is the same as turning the
    BRDF by 90° about the normal — checks t, b = n × t, n and the local coordinates."""
    c = cam()
    gb = raytrace_sphere_gbuffer(c)
    src = Anisotropic()
    b = np.cross(gb.normal.astype(float), gb.tangent.astype(float))
    gb_turned = GBuffer(gb.position, gb.normal, b.astype(np.float32), gb.mask)
    a, _ = shade_gbuffer(gb_turned, c, LIGHTS, src)
    r, _ = shade_gbuffer(gb, c, LIGHTS, Rotated(src))
    np.testing.assert_allclose(a, r, rtol=1e-6, atol=1e-12)
    # and the anisotropy is visible: the unturned image differs
    u, _ = shade_gbuffer(gb, c, LIGHTS, src)
    assert np.abs(u - a).max() > 1e-2 * np.abs(a).max()


def test_horizon_rule_and_chunking():
    c = cam()
    gb = raytrace_sphere_gbuffer(c)
    # shading normals turned away from the viewer (n.v <= 0) shade to exactly 0
    away = GBuffer(gb.position, -gb.normal, gb.tangent, gb.mask)
    hdr, _ = shade_gbuffer(away, c, LIGHTS, Lambert())
    # a back-facing normal only sees lights behind the sphere; none of them counts, as v is below
    assert (hdr == 0).all()
    full, _ = shade_gbuffer(gb, c, LIGHTS, Anisotropic())
    small, _ = shade_gbuffer(gb, c, LIGHTS, Anisotropic(), chunk=37)
    np.testing.assert_array_equal(full, small)


def test_light_below_horizon_contributes_nothing():
    c = cam()
    gb = raytrace_sphere_gbuffer(c)
    front = [Light("directional", [0.0, 0.0, 1.0], 1.0)]
    back = [Light("directional", [0.0, 0.0, -1.0], 5.0)]
    a, _ = shade_gbuffer(gb, c, front, Lambert())
    b, _ = shade_gbuffer(gb, c, front + back, Lambert())
    # the back light lights pixels with n.z < 0 only; the camera sees a few of them (eye off-axis)
    nz = gb.normal[..., 2]
    np.testing.assert_array_equal(a[nz >= 0], b[nz >= 0])
    assert (b[gb.mask & (nz < -0.05)] > a[gb.mask & (nz < -0.05)]).all()


def test_bad_light_kind():
    c = cam(8, 8)
    gb = raytrace_sphere_gbuffer(c)
    li = Light("directional", [0, 0, 1], 1.0)
    li.kind = "spot"
    with pytest.raises(Exception, match="spot"):
        shade_gbuffer(gb, c, [li], Lambert())


@pytest.mark.gpu
@pytest.mark.parametrize("layout, fmt", [("pqp", "unorm8"), ("pqp", "log8"), ("pqr", "float16")])
def test_reference_equals_gpu_shader(layout, fmt):
    """The CPU reference on the GPU's own G-buffer reproduces the GPU image of an
    anisotropic factored BRDF (same formula, frame, horizon rule and texture precision)."""
    from brdfactor.render.meshes import knot
    from brdfactor.render.metrics import psnr, psnr_hdr
    from brdfactor.render.renderer import Renderer
    from brdfactor.render.tests.scenes import gpu_or_skip, smooth_texture

    gpu_or_skip()
    n_tex = {"pqp": 2, "pqr": 3}[layout]
    fac = FactoredBRDF([smooth_texture(16, s) for s in range(n_tex)], alpha=[0.9, 0.7, 0.5],
                       layout=layout, maps="parabolic", interpolation="log" if fmt == "log8" else "linear")
    c = Camera(eye=np.array([0.8, 1.2, 2.6]), width=96, height=96, fov_y=45.0)
    mesh = knot(6)
    r = Renderer(texture_format=fmt)
    res = r.render(mesh, fac, c, LIGHTS, exposure=1.3, operator="reinhard")
    gb = r.gbuffer(mesh, c)
    np.testing.assert_array_equal(gb.mask, res.mask)
    hdr, srgb = shade_gbuffer(gb, c, LIGHTS, fac, 1.3, "reinhard", quantize=fmt)
    m = gb.mask
    assert m.sum() > 1000
    assert psnr(srgb, res.image, m) > TOL["gpu_cpu_psnr"]
    assert psnr_hdr(hdr, res.hdr, m) > TOL["gpu_cpu_psnr"]
