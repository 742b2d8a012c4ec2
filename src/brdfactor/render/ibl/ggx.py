r"""The standard engine path, for comparison: a split-sum GGX material (Karis 2013).

A dielectric (or metallic) GGX microfacet specular with Smith height-correlated
visibility (Heitz 2014) and Schlick's Fresnel, plus a Lambertian diffuse:

.. math:: f = \frac{\rho}{\pi} + \frac{D(h)\,V(l, v)\,F(l\cdot h)}{1}, \qquad
          V = \frac{1/2}{l_z\sqrt{v_z^2(1-\alpha^2)+\alpha^2} + v_z\sqrt{l_z^2(1-\alpha^2)+\alpha^2}},
          \qquad \alpha = r^2 .

Under an environment: :math:`L = \frac{\rho}{\pi} E_{SH}(n) + P_r(\mathbf r)\,(F_0\,A(n\cdot v, r) + B(n\cdot v, r))`,
with :math:`E_{SH}` the nine-coefficient irradiance (:mod:`.sh`), :math:`P_r` the environment
prefiltered with the GGX lobe of roughness *r* about the mirror direction under the
:math:`n = v = \mathbf r` assumption (:func:`ggx_stack`, :data:`GGX_LAYERS` roughness layers),
and the directional-albedo table :math:`(A, B)` over :math:`(n\cdot v, r)` (:func:`dfg_table`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .prefilter import filtered_layers

#: roughness layers of the prefiltered GGX stack (layer k: r = k / (GGX_LAYERS - 1))
GGX_LAYERS = 8
#: the (n·v, roughness) resolution of the DFG table and its quadrature grid per side
DFG_RES, DFG_QUADRATURE = 32, 64


def ggx_d(cos_h: np.ndarray, alpha: float) -> np.ndarray:
    """The GGX (Trowbridge–Reitz) distribution of microfacet normals at :math:`\\cos\\theta_h`."""
    a2 = max(float(alpha), 1e-4) ** 2
    c2 = np.clip(cos_h, 0.0, 1.0) ** 2
    return a2 / (np.pi * (c2 * (a2 - 1.0) + 1.0) ** 2)


def ggx_kernel(roughness: float):
    """The prefiltering kernel of roughness *r* about the mirror direction: :math:`D(\\cos(\\gamma/2))
    \\max(\\cos\\gamma, 0)` (n = v = r), normalised by :func:`~.prefilter.convolve`."""
    alpha = max(float(roughness), 0.02) ** 2
    return lambda c: ggx_d(np.sqrt(np.clip((1.0 + c) / 2.0, 0.0, 1.0)), alpha) * np.maximum(c, 0.0)


def ggx_stack(pixels: np.ndarray, layers: int = GGX_LAYERS) -> np.ndarray:
    """``(layers, H, 2H, 3)`` float32: layer 0 the map itself (a mirror), layer k the map
    filtered with :func:`ggx_kernel` of roughness ``k / (layers - 1)`` (above the default rows,
    each at the rows its lobe needs, :func:`~.prefilter.filtered_layers`: a lobe of
    σ ≈ √2 α about the mirror direction)."""
    rough = [k / (layers - 1) for k in range(1, layers)]
    return filtered_layers(pixels, [(None, 0.0, 0.0)] + [(ggx_kernel(r), np.pi / 2, np.sqrt(2.0) * max(r, 0.02) ** 2)
                                                         for r in rough])


def dfg_table(res: int = DFG_RES, n: int = DFG_QUADRATURE) -> np.ndarray:
    """``(res, res, 2)``: row = roughness, column = n·v (texel centres), the split-sum
    scale and bias :math:`(A, B)` with :math:`\\int f_{spec}\\cos\\theta_l = F_0 A + B`,
    by quadrature over h (stratified GGX sampling of D, midpoints)."""
    mu = (np.arange(res) + 0.5) / res
    rough = (np.arange(res) + 0.5) / res
    u1, u2 = np.meshgrid((np.arange(n) + 0.5) / n, (np.arange(n) + 0.5) / n)
    u1, u2 = u1.ravel(), u2.ravel()
    out = np.zeros((res, res, 2))
    for i, r in enumerate(rough):
        a = max(r * r, 1e-4)
        th = np.arctan(a * np.sqrt(u1 / (1.0 - u1)))
        h = np.stack([np.sin(th) * np.cos(2 * np.pi * u2), np.sin(th) * np.sin(2 * np.pi * u2), np.cos(th)], 1)
        for j, m in enumerate(mu):
            v = np.array([np.sqrt(1 - m * m), 0.0, m])
            vh = h @ v
            l = 2 * vh[:, None] * h - v
            ok = (l[:, 2] > 0) & (vh > 0)
            lz, hz, vhk = l[ok, 2], h[ok, 2], vh[ok]
            vis = 0.5 / (lz * np.sqrt(m * m * (1 - a * a) + a * a) + m * np.sqrt(lz * lz * (1 - a * a) + a * a))
            w = vis * lz * 4 * vhk / hz / u1.size          # f cos / pdf with F = 1, pdf = D hz / (4 vh)
            fc = (1 - vhk) ** 5
            out[i, j] = [(w * (1 - fc)).sum(), (w * fc).sum()]
    return out


@dataclass
class GGXMaterial:
    """A split-sum GGX material (module docstring): diffuse albedo ρ, roughness r, F0."""

    albedo: np.ndarray = None
    roughness: float = 0.3
    f0: np.ndarray = None
    name: str = "ggx-split-sum"

    def __post_init__(self):
        self.albedo = np.broadcast_to(np.asarray(0.5 if self.albedo is None else self.albedo, float), (3,)).copy()
        self.f0 = np.broadcast_to(np.asarray(0.04 if self.f0 is None else self.f0, float), (3,)).copy()
        self.roughness = float(np.clip(self.roughness, 0.0, 1.0))

    shader_key = ("ggx-split-sum",)

    def uniform_rows(self) -> np.ndarray:
        """The material uniform: ``(ρ/π, 0)``, ``(F0, r)``."""
        return np.array([[*(self.albedo / np.pi), 0.0], [*self.f0, self.roughness]], np.float32)

    def storage_bytes(self) -> int:
        return 28

    def wgsl(self) -> str:
        return GGX_WGSL


GGX_WGSL = """\
// Split-sum GGX material (brdfactor.render.ibl.ggx): Lambert + GGX, Smith height-correlated
// visibility, Schlick Fresnel.
struct BrdfMaterial {
    alpha: vec4<f32>,   // rho / pi
    spec: vec4<f32>,    // F0 (rgb), roughness (w)
};

@group(1) @binding(16) var<uniform> brdf_material: BrdfMaterial;

struct BrdfView {
    f: vec3<f32>,
};

fn brdf_view(v: vec3<f32>) -> BrdfView {
    return BrdfView(brdf_material.alpha.rgb);
}

fn brdf_light(l: vec3<f32>, v: vec3<f32>, fv: BrdfView) -> vec3<f32> {
    let h = normalize(l + v);
    let a = max(brdf_material.spec.w * brdf_material.spec.w, 0.01);
    let a2 = a * a;
    let q = h.z * h.z * (a2 - 1.0) + 1.0;
    let d = a2 / (3.14159265 * q * q);
    let vis = 0.5 / (l.z * sqrt(v.z * v.z * (1.0 - a2) + a2) + v.z * sqrt(l.z * l.z * (1.0 - a2) + a2));
    let f0 = brdf_material.spec.rgb;
    let f = f0 + (1.0 - f0) * pow(1.0 - clamp(dot(l, h), 0.0, 1.0), 5.0);
    return fv.f + d * vis * f;
}
"""
