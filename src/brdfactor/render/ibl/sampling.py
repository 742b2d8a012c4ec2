r"""Direction samplers for the image-based lighting integral, in solid-angle measure.

Every sampler maps uniform variates ``u (N, 2)`` in [0, 1)² to directions and gives
the density of what it draws, with respect to solid angle on the unit sphere:

* a **local** sampler (``frame = "local"``: a BRDF's) draws :math:`\omega_i` in the
  shading frame (z the normal) given the view direction, ``sample(u, wo) -> (wi, pdf)``
  and ``pdf(wi, wo)``;
* a **world** sampler (``frame = "world"``: the environment's) draws world directions,
  ``sample(u) -> (directions, pdf)`` and ``pdf(directions)``.

A drawn direction whose returned ``pdf`` is 0 is a *failed* sample (it contributes
nothing); ``pdf(...)`` is the density of the successful ones, so a sampler may be
defective (total mass below 1) and the Monte Carlo estimator stays unbiased wherever
that density is positive.

This module holds the cosine-weighted hemisphere and the environment map samplers;
sampling from a factored BRDF is :mod:`.factored`, their combination :mod:`.mis`.
"""
from __future__ import annotations

import numpy as np

from ..envmaps import EnvMap, direction_to_uv, rotation_y, uv_to_direction
from .distributions import Piecewise2D

#: the bilinear lookup's mean over a texel, per axis: 1/8 of each neighbour, 3/4 of itself
_TEXEL_MEAN = (0.125, 0.75, 0.125)


class CosineHemisphere:
    r"""Cosine-weighted directions about the normal (local frame; Malley's method).

    .. math:: \omega = (\sqrt{u_0}\cos 2\pi u_1,\ \sqrt{u_0}\sin 2\pi u_1,\ \sqrt{1 - u_0}),
              \qquad p(\omega) = \frac{\max(\omega_z, 0)}{\pi}.

    The view direction is accepted and ignored, so this is a local sampler.
    """

    frame = "local"
    name = "cosine"

    def sample(self, u, wo=None):
        """Directions ``wi (N, 3)`` and their density ``pdf (N,)`` from ``u (N, 2)``."""
        u = np.asarray(u, dtype=np.float64).reshape(-1, 2)
        r = np.sqrt(u[:, 0])
        phi = 2.0 * np.pi * u[:, 1]
        z = np.sqrt(np.maximum(1.0 - u[:, 0], 0.0))
        wi = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
        return wi, z / np.pi

    def pdf(self, wi, wo=None) -> np.ndarray:
        """:math:`\\max(\\omega_z, 0)/\\pi` at directions ``wi (N, 3)``."""
        return np.maximum(np.asarray(wi, dtype=np.float64).reshape(-1, 3)[:, 2], 0.0) / np.pi


def texel_mean_luminance(envmap: EnvMap) -> np.ndarray:
    """Mean of the bilinear lookup's luminance over each texel, ``(H, W)``.

    :meth:`EnvMap.radiance` interpolates between texel centres (wrapping in azimuth,
    clamped at the poles), so over its own texel a lookup averages to
    :math:`\\tfrac34` of the texel plus :math:`\\tfrac18` of each neighbour, per axis. Using
    this mean (not the texel alone) gives a density that is positive wherever the
    looked-up radiance is, even next to a black texel.
    """
    lum = envmap.luminance()
    a, b, c = _TEXEL_MEAN
    lum = a * np.roll(lum, 1, axis=1) + b * lum + c * np.roll(lum, -1, axis=1)
    up = np.concatenate([lum[:1], lum[:-1]], axis=0)
    down = np.concatenate([lum[1:], lum[-1:]], axis=0)
    return a * up + b * lum + c * down


class EnvironmentSampler:
    r"""Directions drawn in proportion to an environment map's radiance (world frame).

    The texel ``(i, j)`` is drawn with probability proportional to its mean luminance
    (:func:`texel_mean_luminance`) times its solid angle (:meth:`EnvMap.solid_angles`,
    :math:`\propto \sin\theta`), by the marginal-conditional 2-D distribution of
    :class:`~.distributions.Piecewise2D` over the image coordinates :math:`(u, v)`
    (Pharr et al., *PBR* 3rd ed., §14.2.4); the point is uniform in :math:`(u, v)`
    inside it. With :math:`\theta = \pi v`, :math:`\phi = 2\pi u` the solid angle is
    :math:`d\omega = 2\pi^2 \sin\theta\, du\, dv`, hence

    .. math:: p(\omega) = \frac{p(u, v)}{2\pi^2 \sin\theta}.

    Directions follow :mod:`brdfactor.render.envmaps.envmap` (``uv_to_direction``) and
    the map's rotation, exactly as :meth:`EnvMap.radiance` looks them up.

    Parameters
    ----------
    envmap : EnvMap
    """

    frame = "world"
    name = "env"

    def __init__(self, envmap: EnvMap):
        self.envmap = envmap
        self.distribution = Piecewise2D(texel_mean_luminance(envmap) * envmap.solid_angles())
        self._to_world = rotation_y(envmap.rotation).T    # grid -> world, as EnvMap.directions
        self._to_grid = rotation_y(-envmap.rotation).T    # world -> grid, as EnvMap.radiance

    def sample(self, u, wo=None):
        """World directions ``(N, 3)`` and their density ``pdf (N,)`` from ``u (N, 2)``."""
        uv, p_uv = self.distribution.sample(u)
        d = uv_to_direction(uv[:, 0], uv[:, 1])
        if self.envmap.rotation:
            d = d @ self._to_world
        return d, self._solid_angle_density(p_uv, uv[:, 1])

    def pdf(self, directions) -> np.ndarray:
        """Density ``(N,)`` at world *directions* ``(N, 3)`` (unit or not, non-zero)."""
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        if self.envmap.rotation:
            d = d @ self._to_grid
        uv = direction_to_uv(d)
        return self._solid_angle_density(self.distribution.pdf(uv), uv[:, 1])

    @staticmethod
    def _solid_angle_density(p_uv: np.ndarray, v: np.ndarray) -> np.ndarray:
        jac = 2.0 * np.pi ** 2 * np.sin(np.pi * v)
        return np.divide(p_uv, jac, out=np.zeros_like(p_uv), where=jac > 0)
