r"""Polar (1-D) maps: a factor that depends on the polar angle θ of its projection only.

For isotropic BRDFs many factors depend on one angle: the distribution of the half
vector on :math:`\theta_h`, Fresnel on :math:`\theta_d`, masking on :math:`\theta_i` and
:math:`\theta_o` (the factors of Bagher, Snyder & Nowrouzezahrai 2016, "A non-parametric
factor microfacet model for isotropic BRDFs"). A polar map sends a direction to

.. math:: s = \Big(\frac{\theta}{\pi/2}\Big)^{\gamma}, \qquad t = \tfrac12,
          \qquad \theta = \operatorname{atan2}\big(\sqrt{x^2 + y^2},\ z\big),

read from a texture of **one row** (``(1, W, 3)``): a 1-D table. At the storage of a
32×32 map such a row has 1,024 texels along θ — 30× the angular resolution — so
sharp highlights become representable. The warp exponent γ puts texels where the BRDF
changes fastest:

``polar``       γ = 1, uniform in θ (θi, θo, θd);
``polar_sqrt``  γ = ½, the √θh binning of the MERL tables (Matusik et al. 2003): half the
                texels within θ < π/8 of the peak.

θ is computed with ``atan2`` (not ``acos z``), well conditioned at the pole where
highlights live, in Python and in the shader twins alike.

For the map interface (:mod:`.base`) the square point is :math:`(a, b) = (2s - 1, 0)`;
:meth:`inverse` gives the direction at azimuth :math:`\varphi = \pi b` (so a texel row
covers every azimuth), and the Jacobian :math:`|d\omega/(da\,db)| = \pi \sin\theta\,
d\theta/da` integrates to 2π over the square, as for every map.
"""
from __future__ import annotations

import numpy as np

from .base import HemisphereMap

_HALF_PI = 0.5 * np.pi


class _Polar(HemisphereMap):
    """Base of the polar maps: subclasses set ``gamma`` (the warp exponent)."""

    #: texture rows a polar map reads (a 1-D table)
    dims = 1
    default_shrink = 1.0
    gamma = 1.0

    def _theta(self, w):
        return np.arctan2(np.hypot(w[:, 0], w[:, 1]), w[:, 2])

    def _to_square(self, w):
        s = np.clip(self._theta(w) / _HALF_PI, 0.0, 1.0) ** self.gamma
        return np.stack([2.0 * s - 1.0, np.zeros_like(s)], axis=1)

    def _from_square(self, ab):
        u = np.clip((ab[:, 0] + 1.0) * 0.5, 0.0, 1.0)
        theta = _HALF_PI * u ** (1.0 / self.gamma)
        phi = np.pi * ab[:, 1]
        st = np.sin(theta)
        return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=1)

    def _square_jacobian(self, ab):
        u = np.clip((ab[:, 0] + 1.0) * 0.5, 0.0, 1.0)
        theta = _HALF_PI * u ** (1.0 / self.gamma)
        with np.errstate(divide="ignore", invalid="ignore"):
            dtheta_da = 0.5 * _HALF_PI / self.gamma * u ** (1.0 / self.gamma - 1.0)
        return np.pi * np.sin(theta) * np.nan_to_num(dtheta_da, posinf=0.0)

    def _inside_square(self, ab):
        return (np.abs(ab[:, 0]) <= 1.0) & (np.abs(ab[:, 1]) <= 1.0)


class PolarMap(_Polar):
    """Polar 1-D map, uniform in θ: s = θ/(π/2), one texture row."""

    map_name = "polar"
    gamma = 1.0
    wgsl = """\
// Polar 1-D map: s = theta / (pi/2) (theta by atan2: exact near the pole), t = 1/2.
fn brdf_map_polar(w: vec3<f32>, shrink: f32) -> vec2<f32> {
    let s = clamp(atan2(length(w.xy), w.z) * 0.63661977236758134, 0.0, 1.0);
    return vec2<f32>(0.5 + 0.5 * shrink * (2.0 * s - 1.0), 0.5);
}
"""
    glsl = """\
vec2 brdf_map_polar(vec3 w, float shrink) {
    float s = clamp(atan(length(w.xy), w.z) * 0.63661977236758134, 0.0, 1.0);
    return vec2(0.5 + 0.5 * shrink * (2.0 * s - 1.0), 0.5);
}
"""


class PolarSqrtMap(_Polar):
    """Polar 1-D map warped like MERL's θh axis: s = √(θ/(π/2)), one texture row."""

    map_name = "polar_sqrt"
    gamma = 0.5
    wgsl = """\
// Polar 1-D map with MERL's sqrt warp: s = sqrt(theta / (pi/2)), t = 1/2.
fn brdf_map_polar_sqrt(w: vec3<f32>, shrink: f32) -> vec2<f32> {
    let s = sqrt(clamp(atan2(length(w.xy), w.z) * 0.63661977236758134, 0.0, 1.0));
    return vec2<f32>(0.5 + 0.5 * shrink * (2.0 * s - 1.0), 0.5);
}
"""
    glsl = """\
vec2 brdf_map_polar_sqrt(vec3 w, float shrink) {
    float s = sqrt(clamp(atan(length(w.xy), w.z) * 0.63661977236758134, 0.0, 1.0));
    return vec2(0.5 + 0.5 * shrink * (2.0 * s - 1.0), 0.5);
}
"""


#: registered by discovery (:data:`brdfactor.factor.maps.MAPS`)
MAPS = (PolarMap, PolarSqrtMap)
