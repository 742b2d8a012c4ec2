"""Test support for the GPU tests: a small UV sphere, an independent CPU shading of a
G-buffer (with ``BRDFSource.eval`` and ``scene.tonemap``), planted materials, PSNR."""
from __future__ import annotations

import numpy as np

from brdfactor.render.mesh import Mesh
from brdfactor.render.scene import Camera, Light, tonemap
from brdfactor.testing import unavailable


def gpu_or_skip():
    """The wgpu device, or skip (fail when BRDFACTOR_REQUIRE_SHARED=1)."""
    from brdfactor.render import gpu

    try:
        return gpu.get_device()
    except Exception as exc:  # no adapter / no wgpu
        unavailable(f"no wgpu adapter: {exc}")


def uv_sphere(n_phi: int = 48, n_theta: int = 24, radius: float = 1.0) -> Mesh:
    """Sphere with the y axis as pole; tangents along +φ (dP/dφ), counter-clockwise faces."""
    th = np.linspace(0, np.pi, n_theta + 1)
    ph = np.linspace(0, 2 * np.pi, n_phi + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.cos(P), np.cos(T), np.sin(T) * np.sin(P)], -1).reshape(-1, 3)
    t = np.stack([-np.sin(P), np.zeros_like(P), np.cos(P)], -1).reshape(-1, 3)
    # make the tangent field turn on the sphere so the anisotropy shows (still ⟂ n)
    faces = []
    for i in range(n_theta):
        for j in range(n_phi):
            a = i * (n_phi + 1) + j
            b, c = a + 1, a + n_phi + 1
            faces += [[a, b, c], [b, c + 1, c]]
    return Mesh((n * radius).astype(np.float32), n.astype(np.float32), t.astype(np.float32),
                np.array(faces, np.uint32), name="uv-sphere")


def camera(size: int = 128, eye=(0.4, 0.6, 3.0)) -> Camera:
    return Camera(eye=np.array(eye, float), width=size, height=size, fov_y=45.0)


def some_lights(n: int = 3):
    """A mix of point and directional lights around the viewer's side."""
    rng = np.random.default_rng(7)
    out = []
    for k in range(n):
        d = rng.normal(size=3)
        d[2] = abs(d[2]) + 0.5
        col = rng.uniform(0.5, 1.5, 3)
        if k % 2 == 0:
            out.append(Light("directional", d, col))
        else:
            out.append(Light("point", 3.0 * d / np.linalg.norm(d), 9.0 * col))
    return out


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def cpu_shade(gb, eval_fn, cam: Camera, lights, exposure=1.0, operator="reinhard"):
    """Shade a G-buffer on the CPU (float64): returns (display in [0, 1] (H, W, 3), hdr)."""
    m = gb.mask
    p = gb.position[m].astype(np.float64)
    n = _unit(gb.normal[m].astype(np.float64))
    t = gb.tangent[m].astype(np.float64)
    t = _unit(t - n * np.einsum("ij,ij->i", n, t)[:, None])
    b = np.cross(n, t)

    def local(w):
        return np.stack([np.einsum("ij,ij->i", w, t), np.einsum("ij,ij->i", w, b),
                         np.einsum("ij,ij->i", w, n)], axis=1)

    v = _unit(local(_unit(np.asarray(cam.eye, float) - p)))
    L = np.zeros_like(p)
    for li in lights:
        if li.kind == "point":
            dl = li.position - p
            d2 = np.einsum("ij,ij->i", dl, dl)
            lw, e = dl / np.sqrt(d2)[:, None], li.intensity[None, :] / d2[:, None]
        else:
            lw, e = np.broadcast_to(li.position, p.shape), li.intensity[None, :]
        l = _unit(local(lw))
        L += e * eval_fn(l, v) * np.maximum(l[:, 2:3], 0.0)
    hdr = np.zeros(gb.position.shape)
    hdr[m] = L
    return tonemap(hdr, exposure, operator), hdr


def psnr(a, b, mask=None) -> float:
    """PSNR in dB of two images in [0, 1] (over ``mask`` pixels if given)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if mask is not None:
        a, b = a[mask], b[mask]
    mse = np.mean((a - b) ** 2)
    return float("inf") if mse == 0 else float(10 * np.log10(1.0 / mse))


def map_texture(map_spec, res, seed, lo=0.15):
    """A smooth texture for a map: ``res × res`` for a 2-D map, one row of ``4 res`` texels
    for a polar (1-D) map, as a fit makes them."""
    from brdfactor.factor.maps import get_map

    if get_map(map_spec).dims == 2:
        return smooth_texture(res, seed, lo)
    return smooth_texture(4 * res, seed, lo)[:1]


def smooth_texture(res, seed, lo=0.15):
    """A smooth, positive, anisotropic RGB texture in (lo, 1]."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:res, 0:res] / (res - 1)
    a = rng.uniform(1.0, 4.0, 3)
    c = rng.uniform(0.5, 3.0, 3)
    v = 0.5 + 0.5 * np.sin(a * x[..., None] + c * y[..., None] ** 2 + rng.uniform(0, 6, 3))
    return lo + (1 - lo) * v
