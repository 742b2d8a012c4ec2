"""Built-in environments, so that nothing needs a file: ``white``, ``sky``, ``studio``.

Each is an analytic radiance function of the direction (world frame, y up; see
:mod:`.envmap`) sampled at the texel centres of an ``H x 2H`` map
(:attr:`BuiltinEnv.default_height` rows unless asked otherwise). Their registry is
:data:`ENVIRONMENTS`.

* ``white``: radiance 1 everywhere (the furnace test: a white environment on a surface
  of albedo ρ reflects exactly ρ; the irradiance on any plane is π).
* ``sky``: a clear-sky gradient (pale horizon to blue zenith), a dim ground below the
  horizon, and a sun (4° across, soft-edged) at 40° elevation toward (+x, +z), in front
  of and to the right of the default camera, giving about three quarters of the
  irradiance on a surface facing it.
* ``studio``: a dark room (a faint floor and walls) with three soft rectangular
  softboxes: a warm key above left of the default camera, a large dim cool fill to the
  right, and a bright strip rim light above and behind.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...base.registry import Registry
from ...errors import InputError
from .envmap import EnvMap, uv_to_direction

#: largest map height a built-in is rasterised at
MAX_BUILTIN_HEIGHT = 4096


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def _smoothstep(e0: float, e1: float, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def white(d: np.ndarray) -> np.ndarray:
    """Constant radiance 1 (the furnace test)."""
    return np.ones(d.shape[:-1] + (3,))


#: direction toward the sun of ``sky`` (40° elevation, azimuth 45° from +z toward +x)
SUN_DIRECTION = np.array([np.cos(np.radians(40)) * np.sin(np.radians(45)), np.sin(np.radians(40)),
                          np.cos(np.radians(40)) * np.cos(np.radians(45))])
#: angular radius (degrees) and radiance of the sun disc of ``sky``
SUN_RADIUS_DEG, SUN_RADIANCE = 2.0, np.array([1.0, 0.93, 0.82]) * 1500.0


def sky(d: np.ndarray) -> np.ndarray:
    """A clear sky: a horizon-to-zenith gradient, a dim ground and a soft-edged sun."""
    y = d[..., 1:2]
    t = np.sqrt(np.clip(y, 0.0, 1.0))
    horizon, zenith = np.array([1.15, 1.1, 1.0]), np.array([0.25, 0.45, 0.95])
    ground = np.array([0.16, 0.14, 0.12])
    above = _smoothstep(-0.01, 0.01, y)
    out = above * ((1 - t) * horizon + t * zenith) + (1 - above) * ground
    gamma = np.arccos(np.clip(d @ SUN_DIRECTION, -1.0, 1.0))[..., None]  # angle to the sun
    r, edge = np.radians(SUN_RADIUS_DEG), np.radians(0.5)
    disc = _smoothstep(r + edge, r - edge, gamma)
    glow = 1.5 * np.exp(-0.5 * (gamma / 0.12) ** 2)
    return out + disc * SUN_RADIANCE + above * glow * np.array([1.0, 0.9, 0.7])


#: softboxes of ``studio``: (direction toward its centre, half-width and half-height as
#: tangents of the half-angles, rgb radiance)
SOFTBOXES = (
    (_unit([-0.6, 0.55, 0.6]), (0.35, 0.25), np.array([1.0, 0.96, 0.9]) * 8.0),   # key
    (_unit([0.85, 0.15, 0.5]), (0.5, 0.4), np.array([0.85, 0.92, 1.0]) * 1.5),    # fill
    (_unit([0.0, 0.75, -0.66]), (0.7, 0.1), np.array([1.0, 1.0, 1.0]) * 12.0),    # rim strip
)


def _softbox(d: np.ndarray, centre: np.ndarray, half: tuple) -> np.ndarray:
    """Coverage in [0, 1] of a flat rectangle facing the origin, soft-edged (gnomonic)."""
    a = np.cross([0.0, 1.0, 0.0], centre)
    a = a / np.linalg.norm(a) if np.linalg.norm(a) > 1e-9 else np.array([1.0, 0.0, 0.0])
    b = np.cross(centre, a)
    c = d @ centre
    front = c > 1e-3
    safe = np.where(front, c, 1.0)
    x, y = np.abs(d @ a) / safe, np.abs(d @ b) / safe
    soft = 0.15
    cover = _smoothstep(half[0], half[0] * (1 - soft), x) * _smoothstep(half[1], half[1] * (1 - soft), y)
    return np.where(front, cover, 0.0)


def studio(d: np.ndarray) -> np.ndarray:
    """A dark studio with three soft rectangular softboxes (key, fill, rim)."""
    y = d[..., 1:2]
    out = np.where(y < 0, 0.06, 0.02 + 0.03 * np.clip(y, 0, 1)) * np.array([1.0, 0.97, 0.93])
    for centre, half, radiance in SOFTBOXES:
        out = out + _softbox(d, centre, half)[..., None] * radiance
    return out


@dataclass(frozen=True)
class BuiltinEnv:
    """A built-in environment: ``function(directions (..., 3)) -> radiance (..., 3)``,
    rasterised at texel centres by :meth:`build`."""

    name: str
    function: Callable
    description: str
    default_height: int = 256

    def build(self, height: int | None = None) -> EnvMap:
        """The map, ``height x 2·height`` texels (default :attr:`default_height`)."""
        h = self.default_height if height is None else int(height)
        if not 2 <= h <= MAX_BUILTIN_HEIGHT:
            raise InputError(f"environment {self.name!r}: height must be within 2..{MAX_BUILTIN_HEIGHT}, got {h}")
        v = (np.arange(h) + 0.5) / h
        u = (np.arange(2 * h) + 0.5) / (2 * h)
        d = uv_to_direction(*np.meshgrid(u, v))
        return EnvMap(self.function(d).astype(np.float32), name=self.name)


#: the built-in environments, name -> :class:`BuiltinEnv`
ENVIRONMENTS = Registry("environment", (
    BuiltinEnv("white", white, "constant radiance 1 (furnace test)"),
    BuiltinEnv("sky", sky, "clear-sky gradient, dim ground, sun at 40 degrees elevation"),
    BuiltinEnv("studio", studio, "dark studio with key, fill and rim softboxes"),
))
