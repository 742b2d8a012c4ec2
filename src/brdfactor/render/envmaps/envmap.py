r"""The equirectangular environment map, and brdfactor's environment direction convention.

The convention (written here once)
----------------------------------
World frame: **y up** (the renderer's camera ``up``, :class:`brdfactor.render.scene.Camera`),
right-handed. An environment map is an equirectangular (latitude–longitude) image of
``H`` rows and ``W = 2H`` columns of linear radiance (W·sr⁻¹·m⁻² per channel, or any
consistent unit), float32. A direction ω (pointing *away* from the scene, toward the
light it receives) has image coordinates :math:`u, v \in [0, 1)`:

.. math::
    u = \frac{\operatorname{atan2}(\omega_x, -\omega_z)}{2\pi} \bmod 1, \qquad
    v = \frac{\arccos \omega_y}{\pi},

    \omega(u, v) = (\sin\phi\,\sin\theta,\ \cos\theta,\ -\cos\phi\,\sin\theta),
    \quad \phi = 2\pi u,\ \theta = \pi v.

* **Rows**: row 0 is the top of the image = the zenith (+y, θ = 0); the last row is the
  nadir (−y). The horizon lies between rows ``H/2 − 1`` and ``H/2``. This is the layout
  of ``.hdr`` files written ``-Y H +X W`` (``../shared/data/envmaps/``) and of EXR
  panoramas: the file's top row is the sky.
* **Columns**: azimuth φ = 2πu grows left to right: the left edge (u = 0) looks along
  −z, a quarter (u = ¼) along +x, the centre (u = ½) along +z, three quarters along −x.
  This is Mitsuba 3's ``envmap`` emitter with the identity ``to_world`` (y up), so a
  Monte Carlo reference can be checked against Mitsuba with the same file.
  A camera on the orbit at azimuth *a* (:func:`~brdfactor.render.scene.orbit_direction`:
  azimuth 0 on +z) looks toward the column ``u = (−a/360) mod 1``.
* **Texels**: texel ``(i, j)`` covers ``θ ∈ [πi/H, π(i+1)/H]``, ``φ ∈ [2πj/W, 2π(j+1)/W]``;
  its value is the radiance at its centre. Lookups (:meth:`EnvMap.radiance`) are
  bilinear between texel centres, wrapping in azimuth and clamped at the poles.
  Its solid angle (:meth:`EnvMap.solid_angles`) is the exact band area
  :math:`(\cos\theta_0 - \cos\theta_1)\,\Delta\phi` (= :math:`\sin\theta\,\Delta\theta\,\Delta\phi`
  to second order), so the weights sum to 4π.
* **Rotation** (:meth:`EnvMap.rotated`) by φ degrees turns the environment about +y,
  right-handed (+z toward +x for φ = 90°): the rotated map's radiance toward ω is the
  original's toward :math:`R_y(-\phi)\,\omega`. It is kept as a number and applied at
  lookup, so it is exact and lossless (:meth:`EnvMap.baked` folds it into the pixels).
  A shader applies it the same way: rotate the lookup direction by −φ about y.
"""
from __future__ import annotations

import os

import numpy as np

from ...errors import InputError
from .hdrio import write_linear_image

#: largest number of floats :meth:`EnvMap.irradiance` holds at once (per chunk of normals)
_CHUNK = 1 << 24


def rotation_y(degrees: float) -> np.ndarray:
    """The ``(3, 3)`` rotation by *degrees* about +y, right-handed (+z toward +x)."""
    a = np.radians(float(degrees))
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def direction_to_uv(directions) -> np.ndarray:
    """Image coordinates ``(..., 2)`` ``(u, v)`` in [0, 1) x [0, 1] of *directions*
    ``(..., 3)`` (any non-zero length); see the module docstring."""
    d = _directions(directions)
    u = np.mod(np.arctan2(d[..., 0], -d[..., 2]) / (2 * np.pi), 1.0)
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
    return np.stack([np.where(u >= 1.0, 0.0, u), v], axis=-1)


def uv_to_direction(u, v) -> np.ndarray:
    """Unit directions ``(..., 3)`` at image coordinates *u*, *v* (arrays of one shape)."""
    phi, theta = 2 * np.pi * np.asarray(u, dtype=np.float64), np.pi * np.asarray(v, dtype=np.float64)
    st = np.sin(theta)
    return np.stack([np.sin(phi) * st, np.cos(theta), -np.cos(phi) * st], axis=-1)


def _directions(directions) -> np.ndarray:
    d = np.asarray(directions, dtype=np.float64)
    if d.ndim < 1 or d.shape[-1] != 3:
        raise InputError(f"directions must have shape (..., 3), got {d.shape}")
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    if not np.isfinite(d).all() or (n == 0).any():
        raise InputError("directions must be finite and non-zero")
    return d / n


def _check_pixels(pixels) -> np.ndarray:
    a = np.array(pixels, dtype=np.float32)  # a copy: the map owns its pixels
    if a.ndim != 3 or a.shape[2] != 3:
        raise InputError(f"an environment map is (H, W, 3), got shape {a.shape}")
    h, w = a.shape[:2]
    if h < 2 or w != 2 * h:
        raise InputError(f"an equirectangular environment map has W = 2H (H >= 2); got {w}x{h}")
    if not np.isfinite(a).all():
        raise InputError("environment radiance must be finite (NaN or infinite values found)")
    if (a < 0).any():
        raise InputError(f"environment radiance must be >= 0 (minimum {float(a.min()):.4g})")
    a.setflags(write=False)
    return a


class EnvMap:
    """An equirectangular HDR environment: linear radiance ``float32 (H, 2H, 3)``.

    Directions, texels and rotation follow the module docstring's convention.

    Parameters
    ----------
    pixels : array_like, (H, 2H, 3)
        Linear radiance, row 0 the zenith; finite and >= 0 (copied, then read-only).
    rotation : float
        Degrees about +y applied at lookup (see :meth:`rotated`).
    name : str
        For messages and reports (a built-in name or a file name).

    Examples
    --------
    >>> import numpy as np
    >>> from brdfactor.render.envmaps import get_envmap
    >>> env = get_envmap("white")
    >>> env.radiance([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]).tolist()
    [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]
    >>> bool(abs(env.irradiance([[0.0, 1.0, 0.0]])[0, 0] - np.pi) < 1e-4)
    True
    """

    def __init__(self, pixels, *, rotation: float = 0.0, name: str = ""):
        self._pixels = _check_pixels(pixels)
        rotation = float(rotation)
        if not np.isfinite(rotation):
            raise InputError(f"rotation must be a finite number of degrees, got {rotation}")
        self.rotation = rotation % 360.0
        self.name = str(name)

    # -- the data --
    @property
    def pixels(self) -> np.ndarray:
        """The stored radiance ``float32 (H, W, 3)`` (read-only; without :attr:`rotation`)."""
        return self._pixels

    @property
    def height(self) -> int:
        return self._pixels.shape[0]

    @property
    def width(self) -> int:
        return self._pixels.shape[1]

    @property
    def shape(self) -> tuple:
        return self._pixels.shape

    def __repr__(self) -> str:
        rot = f", rotation={self.rotation:g}" if self.rotation else ""
        return f"EnvMap({self.name or 'unnamed'!r}, {self.width}x{self.height}{rot})"

    # -- new maps --
    def rotated(self, degrees: float) -> EnvMap:
        """This environment turned by *degrees* about +y (right-handed): its radiance
        toward ω is this map's toward :math:`R_y(-\\text{degrees})\\,ω`. Exact (lazy)."""
        return EnvMap._wrap(self._pixels, self.rotation + float(degrees), self.name)

    def scaled(self, factor: float) -> EnvMap:
        """This environment with radiance multiplied by *factor* (finite, >= 0)."""
        factor = float(factor)
        if not (np.isfinite(factor) and factor >= 0):
            raise InputError(f"an intensity scale must be finite and >= 0, got {factor}")
        return EnvMap(self._pixels * np.float32(factor), rotation=self.rotation, name=self.name)

    def baked(self) -> EnvMap:
        """The same environment with :attr:`rotation` folded into the pixels (rotation 0):
        a whole-texel rotation is a column shift (exact), any other is a linear
        interpolation along each row."""
        if self.rotation == 0.0:
            return self
        shift = self.rotation / 360.0 * self.width  # new column j shows old column j + shift
        k = int(np.floor(shift))
        t = np.float32(shift - k)
        a = np.roll(self._pixels, -k, axis=1)
        if t:
            a = (1 - t) * a + t * np.roll(a, -1, axis=1)
        return EnvMap(a, name=self.name)

    def downsampled(self, factor: int) -> EnvMap:
        """A map *factor* times smaller in each direction; each texel is the solid-angle
        weighted mean of its children, so :meth:`mean_radiance` is kept (to rounding)."""
        factor = int(factor)
        h, w = self.height, self.width
        if factor < 1 or h % factor or h // factor < 2:
            raise InputError(f"cannot downsample a {w}x{h} map by {factor}: it must divide {h} "
                             "and leave at least 2 rows")
        weights = self.solid_angles()[:, :1].astype(np.float64)  # (H, 1), same along a row
        a = self._pixels.astype(np.float64) * weights[..., None]
        a = a.reshape(h // factor, factor, w // factor, factor, 3).sum(axis=(1, 3))
        wsum = weights.reshape(h // factor, factor).sum(axis=1)[:, None, None] * factor
        return EnvMap._wrap((a / wsum).astype(np.float32), self.rotation, self.name)

    @classmethod
    def _wrap(cls, pixels: np.ndarray, rotation: float, name: str) -> EnvMap:
        """A map of already-checked *pixels* (not copied again)."""
        env = cls.__new__(cls)
        if pixels.flags.writeable:
            pixels = pixels.copy()
            pixels.setflags(write=False)
        env._pixels, env.rotation, env.name = pixels, float(rotation) % 360.0, name
        return env

    # -- lookups --
    def radiance(self, directions) -> np.ndarray:
        """Radiance ``(..., 3)`` (float64) toward *directions* ``(..., 3)`` (world frame,
        any non-zero length): bilinear between texel centres, wrapping in azimuth,
        clamped at the poles, :attr:`rotation` applied."""
        d = _directions(directions)
        if self.rotation:
            d = d @ rotation_y(-self.rotation).T
        uv = direction_to_uv(d)
        h, w = self.height, self.width
        x, y = uv[..., 0] * w - 0.5, uv[..., 1] * h - 0.5
        x0, y0 = np.floor(x), np.floor(y)
        tx, ty = (x - x0)[..., None], (y - y0)[..., None]
        j0 = x0.astype(np.int64) % w
        j1 = (j0 + 1) % w
        i0 = np.clip(y0.astype(np.int64), 0, h - 1)
        i1 = np.clip(y0.astype(np.int64) + 1, 0, h - 1)
        p = self._pixels
        top = (1 - tx) * p[i0, j0] + tx * p[i0, j1]
        bottom = (1 - tx) * p[i1, j0] + tx * p[i1, j1]
        return (1 - ty) * top + ty * bottom

    def directions(self) -> np.ndarray:
        """World directions ``(H, W, 3)`` of the texel centres, :attr:`rotation` applied
        (so ``radiance(directions())`` is ``pixels`` up to rounding)."""
        i = (np.arange(self.height) + 0.5) / self.height
        j = (np.arange(self.width) + 0.5) / self.width
        d = uv_to_direction(*np.meshgrid(j, i))
        return d @ rotation_y(self.rotation).T if self.rotation else d

    def solid_angles(self) -> np.ndarray:
        """Solid angle ``(H, W)`` (sr) of each texel: the exact band area
        ``(cos θ0 − cos θ1) Δφ``; the weights sum to 4π."""
        edges = np.cos(np.pi * np.arange(self.height + 1) / self.height)
        band = (edges[:-1] - edges[1:]) * (2 * np.pi / self.width)
        return np.broadcast_to(band[:, None], (self.height, self.width)).copy()

    def luminance(self) -> np.ndarray:
        """Luminance ``(H, W)`` of the pixels (Rec. 709 / sRGB primaries), e.g. for
        importance sampling (without :attr:`rotation`: the texel grid's own)."""
        return self._pixels.astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])

    # -- integrals (quadrature over the texels) --
    def mean_radiance(self) -> np.ndarray:
        """The solid-angle weighted mean radiance ``(3,)``: ∫ L dω / 4π (white: 1)."""
        total = np.einsum("hw,hwc->c", self.solid_angles(), self._pixels.astype(np.float64))
        return total / (4 * np.pi)

    def irradiance(self, normals) -> np.ndarray:
        """Irradiance ``(..., 3)`` on surfaces facing *normals* ``(..., 3)``:
        ``Σ L(ω) max(0, n·ω) ΔΩ`` over the texels (white: π). Exact quadrature, cost
        ``O(N · H · W)``: for many normals use a :meth:`downsampled` map."""
        n = _directions(normals)
        shape = n.shape[:-1]
        n = n.reshape(-1, 3)
        dirs = self.directions().reshape(-1, 3)
        weighted = self._pixels.reshape(-1, 3).astype(np.float64) * self.solid_angles().reshape(-1, 1)
        out = np.empty((n.shape[0], 3))
        step = max(1, _CHUNK // dirs.shape[0])
        for s in range(0, n.shape[0], step):
            out[s:s + step] = np.maximum(n[s:s + step] @ dirs.T, 0.0) @ weighted
        return out.reshape(shape + (3,))

    # -- output --
    def save(self, path: str | os.PathLike) -> None:
        """Write the map (rotation baked in) as ``.hdr``, ``.exr`` or ``.pfm``, atomically."""
        write_linear_image(path, self.baked().pixels)
