r"""Concentric equal-area hemisphere map.

Shirley & Chiu's concentric map ("A low distortion map between disk and square",
1997) takes the square [-1, 1]² to the unit disc preserving area ratios; the disc
point at radius r then lifts to the hemisphere with Lambert's equal-area rule
:math:`z = 1 - r^2`, :math:`(x, y) = (d_x, d_y)\sqrt{2 - r^2}` (as in Clarberg,
"Fast equal-area mapping of the (hemi)sphere using SIMD", 2008). Every texel covers
the same solid angle: :math:`|d\omega/(da\,db)| = 2\pi/4 = \pi/2`. The whole square
is used (no wasted corners), so the default shrink is 1.
"""
from __future__ import annotations

import numpy as np

from .base import HemisphereMap

_Q = np.pi / 4


def _square_to_disc(ab):
    a, b = ab[:, 0], ab[:, 1]
    big_a = np.abs(a) >= np.abs(b)
    r = np.where(big_a, a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(big_a, _Q * b / np.where(a == 0, 1, a), 2 * _Q - _Q * a / np.where(b == 0, 1, b))
    phi = np.where((a == 0) & (b == 0), 0.0, phi)
    return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)


def _disc_to_square(d):
    x, y = d[:, 0], d[:, 1]
    r = np.hypot(x, y)
    phi = np.arctan2(y, x)  # (-pi, pi]
    phi = np.where(phi < -_Q, phi + 2 * np.pi, phi)  # [-pi/4, 7pi/4)
    a = np.empty_like(r)
    b = np.empty_like(r)
    s0 = phi < _Q                 # right wedge: a = r
    s1 = (phi >= _Q) & (phi < 3 * _Q)   # top: b = r
    s2 = (phi >= 3 * _Q) & (phi < 5 * _Q)  # left: a = -r
    s3 = phi >= 5 * _Q            # bottom: b = -r
    a[s0], b[s0] = r[s0], r[s0] * phi[s0] / _Q
    b[s1], a[s1] = r[s1], r[s1] * (2 * _Q - phi[s1]) / _Q
    a[s2], b[s2] = -r[s2], -r[s2] * (phi[s2] - 4 * _Q) / _Q
    b[s3], a[s3] = -r[s3], -r[s3] * (6 * _Q - phi[s3]) / _Q
    return np.stack([a, b], axis=1)


class ConcentricMap(HemisphereMap):
    """Concentric (Shirley–Chiu) square→disc, then equal-area disc→hemisphere."""

    map_name = "concentric"
    default_shrink = 1.0
    wgsl = """\
// Concentric equal-area map (Shirley & Chiu 1997, Clarberg 2008): the direction
// drops to the disc point (x, y) / sqrt(1 + z), then the disc goes to the square.
fn brdf_map_concentric(w: vec3<f32>, shrink: f32) -> vec2<f32> {
    let q = 0.78539816339744831;  // pi / 4
    let z = clamp(w.z, 0.0, 1.0);
    let d = w.xy * (1.0 / sqrt(1.0 + z));
    let r = length(d);
    var phi = 0.0;
    if (r > 0.0) {
        phi = atan2(d.y, d.x);  // (-pi, pi]; atan2(0, 0) is undefined in WGSL
    }
    if (phi < -q) {
        phi = phi + 8.0 * q;    // [-pi/4, 7 pi/4)
    }
    var ab: vec2<f32>;
    if (phi < q) {
        ab = vec2<f32>(r, r * phi / q);
    } else if (phi < 3.0 * q) {
        ab = vec2<f32>(r * (2.0 * q - phi) / q, r);
    } else if (phi < 5.0 * q) {
        ab = vec2<f32>(-r, -r * (phi - 4.0 * q) / q);
    } else {
        ab = vec2<f32>(-r * (6.0 * q - phi) / q, -r);
    }
    return 0.5 + 0.5 * shrink * ab;
}
"""
    glsl = """\
vec2 brdf_map_concentric(vec3 w, float shrink) {
    const float q = 0.78539816339744831;
    float z = clamp(w.z, 0.0, 1.0);
    vec2 d = w.xy * (1.0 / sqrt(1.0 + z));
    float r = length(d);
    float phi = (r > 0.0) ? atan(d.y, d.x) : 0.0;
    if (phi < -q) {
        phi += 8.0 * q;
    }
    vec2 ab;
    if (phi < q) {
        ab = vec2(r, r * phi / q);
    } else if (phi < 3.0 * q) {
        ab = vec2(r * (2.0 * q - phi) / q, r);
    } else if (phi < 5.0 * q) {
        ab = vec2(-r, -r * (phi - 4.0 * q) / q);
    } else {
        ab = vec2(-r * (6.0 * q - phi) / q, -r);
    }
    return 0.5 + 0.5 * shrink * ab;
}
"""

    def _to_square(self, w):
        z = np.clip(w[:, 2], 0.0, 1.0)
        scale = 1.0 / np.sqrt(1.0 + z)
        # on the horizon (z = 0) scale = 1 and |(x, y)| = 1: r = 1
        d = w[:, :2] * scale[:, None]
        return _disc_to_square(d)

    def _from_square(self, ab):
        ab = np.clip(ab, -1.0, 1.0)
        d = _square_to_disc(ab)
        r2 = np.einsum("ij,ij->i", d, d)
        s = np.sqrt(np.maximum(2.0 - r2, 0.0))
        return np.stack([d[:, 0] * s, d[:, 1] * s, 1.0 - r2], axis=1)

    def _inside_square(self, ab):
        return np.all(np.abs(ab) <= 1.0, axis=1)

    def _square_jacobian(self, ab):
        return np.full(ab.shape[0], np.pi / 2)


#: registered by discovery (:data:`brdfactor.factor.maps.MAPS`)
MAPS = (ConcentricMap,)
