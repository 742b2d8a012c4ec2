r"""CPU reference shading of a G-buffer with any BRDF source.

For every covered pixel with world position :math:`p`, shading normal :math:`n` and
tangent :math:`t` (from :class:`~brdfactor.render.scene.GBuffer`) the frame is made
orthonormal exactly as the shader does it,

.. math:: n \leftarrow \frac{n}{|n|},\quad t \leftarrow \frac{t - (t\cdot n)n}{|t - (t\cdot n)n|},
          \quad b = n \times t,

the view direction is :math:`v = (e - p)/|e - p|` (``e`` the camera eye), each light
gives :math:`l_k` (point: :math:`(x_k - p)/d_k`, :math:`d_k = |x_k - p|`; directional: its
unit direction toward the light) and the radiance is

.. math:: L = \sum_k E_k\, f(l_k^{loc}, v^{loc})\, \max(n \cdot l_k, 0),
          \qquad E_k = I_k / d_k^2 \text{ (point)},\ I_k \text{ (directional)},

with :math:`w^{loc} = (w \cdot t,\ w \cdot b,\ w \cdot n)` and :math:`f` the source's
:meth:`~brdfactor.base.source.BRDFSource.eval`. **Horizon rule**: ``eval`` is 0 when
:math:`l^{loc}_z \le 0` or :math:`v^{loc}_z \le 0`, so back-facing shading normals
(:math:`n \cdot v \le 0`) and lights below the tangent plane contribute nothing — the
GPU shader returns 0 in the same cases. The background (uncovered pixels) is 0.
The display image is :func:`~brdfactor.render.scene.tonemap` of
``exposure · L``. This is the image defined in :mod:`brdfactor.render.scene`.

:func:`raytrace_sphere_gbuffer` builds an exact G-buffer of a sphere seen by a
pinhole camera (ray–sphere intersection per pixel), so this module can be tested
and used without a GPU.
"""
from __future__ import annotations

import numpy as np

from .._progress import progress_iter
from ..errors import InputError
from ..factor.model import FactoredBRDF
from . import scene as _scene
from .meshes.frames import procedural_tangents
from .scene import Camera, GBuffer

#: pixels shaded per chunk (bounds the temporary memory of a BRDF evaluation)
CHUNK = 1 << 16


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def local_frame(normal: np.ndarray, tangent: np.ndarray):
    """Orthonormal ``(t, b, n)`` rows from (unnormalised) normals and tangents ``(N, 3)``."""
    n = _unit(np.asarray(normal, dtype=np.float64))
    t = np.asarray(tangent, dtype=np.float64)
    t = _unit(t - np.einsum("ij,ij->i", t, n)[:, None] * n)
    return t, np.cross(n, t), n


def _to_local(w, t, b, n):
    return np.stack([np.einsum("ij,ij->i", w, t), np.einsum("ij,ij->i", w, b),
                     np.einsum("ij,ij->i", w, n)], axis=1)


def shade_points(position, normal, tangent, eye, lights, source, *, quantize=None) -> np.ndarray:
    """Radiance ``(N, 3)`` float64 at surface points (the formula of the module docstring).

    Parameters
    ----------
    position, normal, tangent : (N, 3) arrays
        World position, shading normal and tangent of each point.
    eye : (3,) array
        Camera position.
    lights : list of Light
    source : BRDFSource
    quantize : None or a texture format ("log8", "unorm8" / 8, "float16" / 16)
        Passed to ``FactoredBRDF.eval`` (textures as a texture of that format holds
        them); ignored for other sources.
    """
    p = np.asarray(position, dtype=np.float64)
    t, b, n = local_frame(normal, tangent)
    v = _unit(np.asarray(eye, dtype=np.float64)[None, :] - p)
    v_loc = _unit(_to_local(v, t, b, n))
    kw = {"quantize": quantize} if isinstance(source, FactoredBRDF) else {}
    L = np.zeros((p.shape[0], 3))
    for light in lights:
        if light.kind == "point":
            d = np.asarray(light.position, dtype=np.float64)[None, :] - p
            d2 = np.einsum("ij,ij->i", d, d)
            l = _unit(d)
            E = np.divide(1.0, d2, out=np.zeros_like(d2), where=d2 > 0)
        elif light.kind == "directional":
            l = np.broadcast_to(_unit(np.asarray(light.position, dtype=np.float64)), p.shape)
            E = np.ones(p.shape[0])
        else:
            raise InputError(f"unknown light kind {light.kind!r} (point or directional)")
        cos = np.einsum("ij,ij->i", l, n)
        lit = (cos > 0) & (v_loc[:, 2] > 0)
        if not lit.any():
            continue
        l_loc = _unit(_to_local(l[lit], t[lit], b[lit], n[lit]))
        f = source.eval(l_loc, v_loc[lit], check=False, **kw)
        L[lit] += light.intensity[None, :] * f * (E[lit] * cos[lit])[:, None]
    return L


def shade_gbuffer(gbuffer: GBuffer, camera: Camera, lights, source, exposure: float = 1.0,
                  tonemap: str = "reinhard", *, quantize=None, chunk: int = CHUNK,
                  progress: bool = False):
    """Shade a G-buffer on the CPU.

    Parameters
    ----------
    gbuffer : GBuffer
        ``(H, W, 3)`` position/normal/tangent and ``(H, W)`` mask.
    camera : Camera
        Its ``eye`` is the viewpoint.
    lights : list of Light
    source : BRDFSource
        Any source: an analytic model, a measured table, a :class:`FactoredBRDF`.
    exposure : float
        Multiplier applied before the tone map.
    tonemap : {"reinhard", "clamp"}
        The tone map (:func:`brdfactor.render.scene.tonemap`).
    quantize : None or a texture format ("log8", "unorm8" / 8, "float16" / 16)
        Texture storage of a FactoredBRDF (to match the GPU's texture format).
    chunk : int
        Pixels per batch.

    Returns
    -------
    hdr : (H, W, 3) float64
        Linear radiance :math:`L` (before exposure), 0 on the background.
    srgb : (H, W, 3) float64
        Display image in [0, 1]: ``tonemap(exposure · L)``, sRGB encoded.
    """
    mask = np.asarray(gbuffer.mask, dtype=bool)
    H, W = mask.shape
    idx = np.flatnonzero(mask.ravel())
    P = np.asarray(gbuffer.position).reshape(-1, 3)
    N = np.asarray(gbuffer.normal).reshape(-1, 3)
    T = np.asarray(gbuffer.tangent).reshape(-1, 3)
    out = np.zeros((H * W, 3))
    starts = range(0, idx.size, max(int(chunk), 1))
    for s in progress_iter(starts, progress, desc="CPU shading", unit="chunk", leave=True):
        k = idx[s:s + chunk]
        out[k] = shade_points(P[k], N[k], T[k], camera.eye, lights, source, quantize=quantize)
    hdr = out.reshape(H, W, 3)
    return hdr, _scene.tonemap(hdr, exposure, tonemap)


def camera_rays(camera: Camera):
    """Unit world-space ray directions through the pixel centres, ``(H, W, 3)``.

    Pixel ``(row j, column i)`` sits at NDC :math:`x = 2(i + ½)/W - 1`,
    :math:`y = 1 - 2(j + ½)/H` (row 0 at the top, as the GPU's framebuffer), matching
    :meth:`Camera.projection_matrix`.
    """
    V = camera.view_matrix()
    s, u, back = V[0, :3], V[1, :3], V[2, :3]
    th = np.tan(np.radians(camera.fov_y) / 2)
    a = camera.width / camera.height
    x = (2 * (np.arange(camera.width) + 0.5) / camera.width - 1) * th * a
    y = (1 - 2 * (np.arange(camera.height) + 0.5) / camera.height) * th
    d = (x[None, :, None] * s + y[:, None, None] * u - back)
    return _unit(d)


def raytrace_sphere_gbuffer(camera: Camera, center=(0.0, 0.0, 0.0), radius: float = 1.0) -> GBuffer:
    r"""Exact G-buffer of a sphere: first ray–sphere hit per pixel centre.

    The tangent is the sphere's UV tangent about +y,
    :math:`t = \mathrm{normalize}(\hat y \times n)` (the latitude direction, as
    :func:`brdfactor.render.meshes.sphere` has it), with the +x axis within 8.1° of
    the poles (the procedural field of :mod:`brdfactor.render.meshes.frames`).
    """
    c = np.asarray(center, dtype=np.float64)
    e = np.asarray(camera.eye, dtype=np.float64)
    d = camera_rays(camera).reshape(-1, 3)
    oc = e - c
    bq = d @ oc
    disc = bq * bq - (oc @ oc - radius * radius)
    hit = disc >= 0
    tt = -bq - np.sqrt(np.where(hit, disc, 0.0))
    hit &= (tt > camera.near) & (tt < camera.far)
    H, W = camera.height, camera.width
    pos = np.zeros((H * W, 3))
    nrm = np.zeros((H * W, 3))
    tan = np.zeros((H * W, 3))
    pos[hit] = e + tt[hit, None] * d[hit]
    nrm[hit] = _unit(pos[hit] - c)
    tan[hit] = procedural_tangents(nrm[hit])
    shape = (H, W, 3)
    return GBuffer(position=pos.reshape(shape).astype(np.float32),
                   normal=nrm.reshape(shape).astype(np.float32),
                   tangent=tan.reshape(shape).astype(np.float32),
                   mask=hit.reshape(H, W))
