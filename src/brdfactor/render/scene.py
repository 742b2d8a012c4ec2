r"""Scene description shared by the GPU renderer and the CPU reference.

The image both produce is defined once, here:

.. math:: L(x) = \sum_k I_k\, f(\omega_{i,k}, \omega_o)\, \max(n \cdot l_k, 0)
          \quad (\text{point lights: } I_k / d_k^2)

in linear HDR; then ``exposure`` (a multiplier, 2^EV), the tone map, and the sRGB
transfer function (:func:`tonemap`). ``l``, ``v`` are expressed in the local frame
(tangent, bitangent, normal) of each pixel before the BRDF is evaluated.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import unknown_choice


@dataclass
class Light:
    """A point or directional light.

    Attributes
    ----------
    kind : {"point", "directional"}
    position : (3,) array
        World position (point) or direction *toward* the light (directional, unit).
    intensity : (3,) array
        RGB intensity (point: W/sr, falls off as 1/d²; directional: irradiance at normal incidence).
    """

    kind: str = "directional"
    position: np.ndarray = field(default_factory=lambda: np.array([0.5, 1.0, 1.0]))
    intensity: np.ndarray = field(default_factory=lambda: np.array([1.0, 1.0, 1.0]))

    def __post_init__(self):
        self.position = np.asarray(self.position, dtype=np.float64)
        self.intensity = np.broadcast_to(np.asarray(self.intensity, dtype=np.float64), (3,)).copy()
        if self.kind == "directional":
            self.position = self.position / np.linalg.norm(self.position)


@dataclass
class Camera:
    """A pinhole camera looking from ``eye`` at ``target``; ``fov_y`` in degrees."""

    eye: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 3.0]))
    target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    fov_y: float = 40.0
    width: int = 512
    height: int = 512
    near: float = 0.01
    far: float = 100.0

    def view_matrix(self) -> np.ndarray:
        """World -> camera (right-handed, camera looks down -z), 4x4."""
        f = np.asarray(self.target, float) - np.asarray(self.eye, float)
        f /= np.linalg.norm(f)
        s = np.cross(f, self.up)
        s /= np.linalg.norm(s)
        u = np.cross(s, f)
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = s, u, -f
        m[:3, 3] = -m[:3, :3] @ np.asarray(self.eye, float)
        return m

    def projection_matrix(self) -> np.ndarray:
        """Camera -> clip space with WebGPU's depth range [0, 1], 4x4."""
        t = 1.0 / np.tan(np.radians(self.fov_y) / 2)
        a = self.width / self.height
        n, f = self.near, self.far
        m = np.zeros((4, 4))
        m[0, 0], m[1, 1] = t / a, t
        m[2, 2], m[2, 3] = f / (n - f), n * f / (n - f)
        m[3, 2] = -1.0
        return m


@dataclass
class GBuffer:
    """Per-pixel geometry read back from the GPU (or rasterised on the CPU).

    Attributes
    ----------
    position, normal, tangent : (H, W, 3) float32 arrays
        World-space position, unit shading normal, unit tangent (orthogonalised
        against the normal); the bitangent is ``cross(normal, tangent)``.
    mask : (H, W) bool
        True where a surface covers the pixel.

    Notes
    -----
    The convention shared by the GPU shading pass and the G-buffer pass (one vertex
    stage, so both see the same values): the vertex position, normal and tangent are
    interpolated perspective-correctly at the pixel centre; then, per pixel,
    ``n = normalize(N)``, ``t = normalize(T - n (n·T))`` (Gram–Schmidt),
    ``b = cross(n, t)``. The stored normal and tangent are these ``n`` and ``t``, so a
    CPU shader that uses them (re-normalising is harmless) evaluates exactly the
    frame the GPU shaded with.
    """

    position: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    mask: np.ndarray


def srgb_encode(x: np.ndarray) -> np.ndarray:
    """Linear [0, 1] -> sRGB-encoded [0, 1] (IEC 61966-2-1)."""
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def tonemap(radiance: np.ndarray, exposure: float = 1.0, operator: str = "reinhard") -> np.ndarray:
    """HDR radiance -> display sRGB in [0, 1]: scale by ``exposure``, tone map, encode.

    ``operator``: "reinhard" (x/(1+x), per channel) or "clamp" (min(x, 1)).
    The WGSL shader implements the same functions.
    """
    x = np.asarray(radiance, dtype=np.float64) * exposure
    if operator == "reinhard":
        x = x / (1.0 + x)
    elif operator == "clamp":
        x = np.minimum(x, 1.0)
    else:
        raise unknown_choice("tone map", operator, ["reinhard", "clamp"])
    return srgb_encode(x)


# ----------------------------------------------------------------- good defaults
#: the part of the frame's smaller half-extent an auto-framed mesh fills
FILL = 0.92
#: auto exposure: the percentile of the covered pixels' brightest channel, and the
#: pre-tone-map value it is mapped to (Reinhard x/(1+x): 1 -> 0.5, sRGB 188/255)
EXPOSURE_PERCENTILE = 97.0
EXPOSURE_TARGET = {"reinhard": 1.0, "clamp": 0.8}
#: the range of exposures auto exposure picks from (and numeric exposures must be in)
EXPOSURE_RANGE = (2.0 ** -40, 2.0 ** 40)


def orbit_direction(azimuth: float, elevation: float) -> np.ndarray:
    """Unit vector from the target to an orbiting eye (degrees; y up, azimuth 0 on +z)."""
    az, el = np.radians(azimuth), np.radians(elevation)
    return np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)])


def fit_camera(points, width: int, height: int, *, azimuth: float = 20.0, elevation: float = 15.0,
               fov_y: float = 40.0, fill: float = FILL) -> Camera:
    r"""A camera looking at *points* (the mesh's vertices, ``(N, 3)``) from the orbit
    direction (*azimuth*, *elevation*), placed so that the points fill *fill* of the
    frame in its limiting direction (the aspect ratio counts), centred.

    For a view direction :math:`w` and image axes :math:`s, u` (half-extents
    :math:`t_x = f\,a\tan(\phi/2)`, :math:`t_y = f\tan(\phi/2)`), a point at lateral
    offsets :math:`(x, y)` and depth :math:`z` toward the eye projects inside the frame
    iff the distance :math:`d \ge z + |x|/t_x` and :math:`d \ge z + |y|/t_y`: the
    smallest such :math:`d` frames every point tightly. The target is first moved to
    the centre of the projected bounding box (two passes), so the mesh is centred too.
    The near and far planes bracket the points.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(float(np.linalg.norm(p - centre, axis=1).max()), 1e-12)
    w = orbit_direction(azimuth, elevation)
    up = np.array([0.0, 1.0, 0.0]) if abs(w[1]) < 0.999 else np.array([0.0, 0.0, -1.0])
    s = np.cross(up, w)
    s /= np.linalg.norm(s)
    u = np.cross(w, s)
    ty = fill * np.tan(np.radians(fov_y) / 2)
    tx = ty * width / height
    target = centre
    for _ in range(2):
        q = p - target
        x, y, z = q @ s, q @ u, q @ w
        d = max(float(np.max(np.maximum(z + np.abs(x) / tx, z + np.abs(y) / ty))), float(z.max()) + 0.05 * radius)
        # recentre on the middle of the projected extent (at the target's depth)
        px, py = x / (d - z), y / (d - z)
        target = target + (0.5 * (px.max() + px.min()) * s + 0.5 * (py.max() + py.min()) * u) * d
    q = p - target
    x, y, z = q @ s, q @ u, q @ w
    d = max(float(np.max(np.maximum(z + np.abs(x) / tx, z + np.abs(y) / ty))), float(z.max()) + 0.05 * radius)
    near = max(1e-3 * d, 0.5 * (d - float(z.max())))
    far = 2.0 * (d - float(z.min())) + radius
    return Camera(eye=target + d * w, target=target, up=up, fov_y=fov_y, width=width, height=height,
                  near=near, far=far)


def auto_exposure(radiance, mask, operator: str = "reinhard") -> float:
    """The exposure that maps the :data:`EXPOSURE_PERCENTILE` th percentile of the
    covered pixels' brightest channel to :data:`EXPOSURE_TARGET` (before the tone map).

    The brightest channel, not the luminance, so a saturated colour (a garnet red)
    is exposed as bright as a grey and does not clip under ``clamp``. 1 when nothing
    is covered or lit; always within :data:`EXPOSURE_RANGE`.
    """
    if operator not in EXPOSURE_TARGET:
        raise unknown_choice("tone map", operator, list(EXPOSURE_TARGET))
    L = np.asarray(radiance, dtype=np.float64)[..., :3]
    m = np.asarray(mask, dtype=bool)
    v = L[m].max(axis=-1) if m.any() else np.zeros(0)
    v = v[np.isfinite(v)]
    v = v[v > 0]
    if v.size == 0:
        return 1.0
    level = float(np.percentile(v, EXPOSURE_PERCENTILE))
    if not level > 0:
        return 1.0
    return float(np.clip(EXPOSURE_TARGET[operator] / level, *EXPOSURE_RANGE))
