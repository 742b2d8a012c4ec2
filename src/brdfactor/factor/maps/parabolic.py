r"""Parabolic map (Heidrich & Seidel, "View-independent environment maps", 1998).

.. math:: (a, b) = \frac{(x, y)}{1 + z}, \qquad
          \omega = \frac{(2a,\ 2b,\ 1 - a^2 - b^2)}{1 + a^2 + b^2},
          \qquad \left|\frac{d\omega}{da\,db}\right| = \frac{4}{(1 + a^2 + b^2)^2}.

The hemisphere fills the unit disc; the 2001 paper and its factor database used it
with shrink 7/8 (so ``s = ½ + 7/16 · x/(1+z)``), the default here so those maps read
back exactly. Texels outside the disc map to the lower hemisphere.
"""
from __future__ import annotations

import numpy as np

from .base import HemisphereMap


class ParabolicMap(HemisphereMap):
    """Parabolic hemisphere map (default shrink 7/8, as in the 2001 database)."""

    map_name = "parabolic"
    default_shrink = 7.0 / 8.0
    wgsl = """\
// Parabolic map (Heidrich & Seidel 1998): s,t = 1/2 + shrink/2 * (x, y) / (1 + z).
fn brdf_map_parabolic(w: vec3<f32>, shrink: f32) -> vec2<f32> {
    return 0.5 + 0.5 * shrink * w.xy / (1.0 + w.z);
}
"""
    glsl = """\
vec2 brdf_map_parabolic(vec3 w, float shrink) {
    return 0.5 + 0.5 * shrink * w.xy / (1.0 + w.z);
}
"""

    def _to_square(self, w):
        return w[:, :2] / (1.0 + w[:, 2:3])

    def _from_square(self, ab):
        r2 = np.einsum("ij,ij->i", ab, ab)
        d = 1.0 + r2
        return np.stack([2 * ab[:, 0] / d, 2 * ab[:, 1] / d, (1.0 - r2) / d], axis=1)

    def _square_jacobian(self, ab):
        r2 = np.einsum("ij,ij->i", ab, ab)
        return 4.0 / (1.0 + r2) ** 2


#: registered by discovery (:data:`brdfactor.factor.maps.MAPS`)
MAPS = (ParabolicMap,)
