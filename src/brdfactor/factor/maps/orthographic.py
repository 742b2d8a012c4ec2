r"""Orthographic hemisphere projection (the "hemisphere map" of Kautz & McCool 1999).

.. math:: (a, b) = (x, y), \qquad \omega = (a, b, \sqrt{1 - a^2 - b^2}),
          \qquad \left|\frac{d\omega}{da\,db}\right| = \frac{1}{z}.

Points outside the unit disc are clamped onto the horizon. Resolution is high near
the horizon (in s, t) and the Jacobian diverges there; it is capped at 1/z >= 1e-3.
"""
from __future__ import annotations

import numpy as np

from .base import HemisphereMap


class OrthographicMap(HemisphereMap):
    """Orthographic (parallel) projection of the hemisphere onto the disc."""

    map_name = "orthographic"
    default_shrink = 1.0
    wgsl = """\
// Orthographic map: s,t = 1/2 + shrink/2 * (x, y).
fn brdf_map_orthographic(w: vec3<f32>, shrink: f32) -> vec2<f32> {
    return 0.5 + 0.5 * shrink * w.xy;
}
"""
    glsl = """\
vec2 brdf_map_orthographic(vec3 w, float shrink) {
    return 0.5 + 0.5 * shrink * w.xy;
}
"""

    def _to_square(self, w):
        return w[:, :2].copy()

    def _from_square(self, ab):
        r2 = np.einsum("ij,ij->i", ab, ab)
        scale = np.where(r2 > 1.0, 1.0 / np.sqrt(np.maximum(r2, 1e-300)), 1.0)
        a, b = ab[:, 0] * scale, ab[:, 1] * scale
        z = np.sqrt(np.clip(1.0 - a * a - b * b, 0.0, 1.0))
        return np.stack([a, b, z], axis=1)

    def _inside_square(self, ab):
        return np.einsum("ij,ij->i", ab, ab) <= 1.0

    def _square_jacobian(self, ab):
        r2 = np.einsum("ij,ij->i", ab, ab)
        z = np.sqrt(np.clip(1.0 - r2, 0.0, 1.0))
        return 1.0 / np.maximum(z, 1e-3)


#: registered by discovery (:data:`brdfactor.factor.maps.MAPS`)
MAPS = (OrthographicMap,)
