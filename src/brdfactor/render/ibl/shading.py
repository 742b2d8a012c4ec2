r"""WGSL of the environment term, pasted into the scene shader at its ``{{ENV}}`` marker.

Every variant defines ``env_radiance(s: Surface, v, vw, fv) -> vec3<f32>`` (``v`` the local,
``vw`` the world view direction) for :func:`brdfactor.render.shaders.scene_wgsl`; the scene
shader adds it to the point-light sum. Without an environment the stub returns 0 and the
module has no bind group 2. Bind group 2 (:data:`ENV_GROUP`):

=========  ==========================================================================
binding 0  sampler of the prefiltered layers (linear; repeat in u, clamp in v and w)
binding 1  the layers, ``texture_3d<f32>`` (rgba16float; x, y equirectangular, unrotated; z the
           layer): one trilinear lookup reads a fractional layer
binding 2  ``EnvParams`` (:func:`env_uniform`): rotation, top layer, table shrink, SH rows
binding 3  sampler of the material's tables (linear, clamp to edge)
binding 4+ the lobe table of a factored material (:meth:`~.lobes.ViewTable.textures`), its
           FIS taps (:meth:`~.fis.FISTable.textures`: an ``N x 1`` row read by ``textureLoad``
           and a texture array of the tabulated weights), or the DFG table of the split-sum
           GGX material
=========  ==========================================================================

Kinds (:func:`env_kind`): ``"factored"`` (the lobe table, :mod:`.realtime`; ``taps`` 1 or 4,
``diffuse`` the n = 1 layer or SH; or, ``method="fis"``, the taps of :mod:`.fis`), ``"ggx"``
(:mod:`.ggx`) and ``"lambert"`` (SH irradiance).
"""
from __future__ import annotations

import numpy as np

from ...errors import InputError
from ...factor.model import FactoredBRDF
from ..materials import LambertMaterial
from .ggx import GGXMaterial
from .lobes import TAP_OFFSETS
from .sh import irradiance_coefficients

#: the bind group of the environment
ENV_GROUP = 2
#: bytes of the EnvParams uniform: 2 vec4 + 9 SH rows
ENV_UNIFORM_BYTES = 16 * 11

NO_ENV = """\
fn env_radiance(s: Surface, v: vec3<f32>, vw: vec3<f32>, fv: BrdfView) -> vec3<f32> {
    return vec3<f32>(0.0);
}
"""

COMMON = """\
struct EnvParams {
    // x, y: cos and sin of the rotation about +y; z: the top layer index
    frame: vec4<f32>,
    // x: shrink of the lobe table's parabolic map
    table: vec4<f32>,
    // the nine SH rows A_l * L_lm (rgb)
    sh: array<vec4<f32>, 9>,
};

@group(2) @binding(0) var env_sampler: sampler;
@group(2) @binding(1) var env_layers: texture_3d<f32>;
@group(2) @binding(2) var<uniform> env_params: EnvParams;

// A world direction in the map's frame (turned by -rotation about +y), then its
// equirectangular (u, v): u = atan2(x, -z) / 2pi (the sampler repeats), v = acos(y) / pi.
fn env_uv(w: vec3<f32>) -> vec2<f32> {
    let c = env_params.frame.x;
    let s = env_params.frame.y;
    let d = vec3<f32>(c * w.x - s * w.z, w.y, s * w.x + c * w.z);
    return vec2<f32>(atan2(d.x, -d.z) * 0.15915494309, acos(clamp(d.y, -1.0, 1.0)) * 0.31830988618);
}

// The layers at a fractional level, linear between the two nearest (trilinear filtering).
fn env_layer(w: vec3<f32>, level: f32) -> vec3<f32> {
    let top = env_params.frame.z;
    let z = (clamp(level, 0.0, top) + 0.5) / (top + 1.0);
    return textureSampleLevel(env_layers, env_sampler, vec3<f32>(env_uv(w), z), 0.0).rgb;
}

// Irradiance from nine SH coefficients (Ramamoorthi & Hanrahan 2001).
fn env_sh(n: vec3<f32>) -> vec3<f32> {
    let c = env_params.frame.x;
    let s = env_params.frame.y;
    let d = vec3<f32>(c * n.x - s * n.z, n.y, s * n.x + c * n.z);
    let q = env_params.sh;
    var e = 0.282094792 * q[0].rgb + 0.488602512 * (d.y * q[1].rgb + d.z * q[2].rgb + d.x * q[3].rgb);
    e = e + 1.092548431 * (d.x * d.y * q[4].rgb + d.y * d.z * q[5].rgb + d.x * d.z * q[7].rgb);
    e = e + 0.315391565 * (3.0 * d.z * d.z - 1.0) * q[6].rgb + 0.546274215 * (d.x * d.x - d.y * d.y) * q[8].rgb;
    return max(e, vec3<f32>(0.0));
}
"""

TABLE_BINDINGS = """\
@group(2) @binding(3) var env_table_sampler: sampler;
"""

LAMBERT = """\
fn env_radiance(s: Surface, v: vec3<f32>, vw: vec3<f32>, fv: BrdfView) -> vec3<f32> {
    return brdf_material.alpha.rgb * env_sh(s.n);
}
"""

GGX = """\
@group(2) @binding(4) var env_dfg: texture_2d<f32>;

fn env_radiance(s: Surface, v: vec3<f32>, vw: vec3<f32>, fv: BrdfView) -> vec3<f32> {
    let r = reflect(-vw, s.n);
    let rough = brdf_material.spec.w;
    let ab = textureSampleLevel(env_dfg, env_table_sampler, vec2<f32>(v.z, rough), 0.0).xy;
    let pre = env_layer(r, rough * env_params.frame.z);
    return brdf_material.alpha.rgb * env_sh(s.n) + pre * (brdf_material.spec.rgb * ab.x + ab.y);
}
"""


FIS = """\
@group(2) @binding(4) var env_tab0: texture_2d<f32>;
@group(2) @binding(5) var env_tab1: texture_2d_array<f32>;

// Filtered importance sampling (brdfactor.render.ibl.fis): kd E(n) + sum_j w_j(v) (v.h_j)
// cos(l_j) P_level(omega_j)(l_j); the taps (h_j, log2 omega_h) one texel each, their weights
// w_j = 4 omega_h (f - kd) tabulated over the view map (one array layer a tap).
fn env_radiance(s: Surface, v: vec3<f32>, vw: vec3<f32>, fv: BrdfView) -> vec3<f32> {
    let st = 0.5 + 0.5 * env_params.table.x * v.xy / (1.0 + v.z);
    let taps = textureDimensions(env_tab0).x;
    var spec = vec3<f32>(0.0);
    for (var j = 0u; j < taps; j = j + 1u) {
        let tap = textureLoad(env_tab0, vec2<u32>(j, 0u), 0);
        let h = normalize(tap.xyz);
        let oh = dot(v, h);
        let l = 2.0 * oh * h - v;
        if (oh > 0.0 && l.z > 0.0) {
            let level = log2(max(6.28318530718 / (4.0 * oh * exp2(tap.w)) - 1.0, 1.0));
            let lw = l.x * s.t + l.y * s.b + l.z * s.n;
            let w = textureSampleLevel(env_tab1, env_table_sampler, st, i32(j), 0.0).rgb;
            spec = spec + w * (l.z * oh) * env_layer(lw, level);
        }
    }
    return brdf_material.kd.rgb * env_sh(s.n) + spec;
}
"""


def table_views(taps: int, planar: bool = False, method: str = "lobe") -> list:
    """The view dimension of each table texture a factored variant reads (binding 4 on)."""
    if method == "fis":
        return ["2d", "2d-array"]
    return ["2d"] * (2 if planar else (4 if taps > 1 else 3))


def _factored(taps: int, diffuse: str, planar: bool = False) -> str:
    """``env_radiance`` of a factored material: the lobe table at the view direction."""
    n_tex = len(table_views(taps, planar))
    lines = [f"@group(2) @binding({4 + k}) var env_tab{k}: texture_2d<f32>;" for k in range(n_tex)]
    lines += ["", "fn env_radiance(s: Surface, v: vec3<f32>, vw: vec3<f32>, fv: BrdfView) -> vec3<f32> {",
              "    let st = 0.5 + 0.5 * env_params.table.x * v.xy / (1.0 + v.z);",
              "    let t0 = textureSampleLevel(env_tab0, env_table_sampler, st, 0.0);",
              "    let t1 = textureSampleLevel(env_tab1, env_table_sampler, st, 0.0);"]
    if planar:  # the axis in the plane of incidence, sin θ_d = t1.w toward the mirror side (world frame)
        lines += ["    let m = dot(vw, s.n) * s.n - vw;",
                  "    let d = t1.w * m * inverseSqrt(max(dot(m, m), 1e-12)) + sqrt(max(1.0 - t1.w * t1.w, 0.0)) * s.n;"]
    else:
        lines += ["    let dl = normalize(textureSampleLevel(env_tab2, env_table_sampler, st, 0.0).xyz);",
                  "    let d = dl.x * s.t + dl.y * s.b + dl.z * s.n;"]
    if diffuse == "sh":
        lines.append("    let irr = env_sh(s.n) * 0.31830988618;")
    else:
        lines.append("    let irr = env_layer(s.n, 0.0);")
    if taps == 1:
        lines.append("    let spec = env_layer(d, t0.w);")
    else:
        offsets = ", ".join(f"{u:.9g}" for u in TAP_OFFSETS[taps])
        lines += ["    let el = textureSampleLevel(env_tab3, env_table_sampler, st, 0.0).xyz;",
                  "    let e1l = normalize(el - dot(el, dl) * dl);",
                  "    let e1 = t1.w * (e1l.x * s.t + e1l.y * s.b + e1l.z * s.n);",
                  f"    let offsets = array<f32, {taps}>({offsets});",
                  "    var spec = vec3<f32>(0.0);",
                  f"    for (var k = 0; k < {taps}; k = k + 1) {{",
                  "        spec = spec + env_layer(normalize(d + offsets[k] * e1), t0.w);",
                  "    }",
                  f"    spec = spec * {1.0 / taps:.9g};"]
    lines += ["    return t0.rgb * irr + t1.rgb * spec;", "}"]
    return "\n".join(lines) + "\n"


def env_kind(material) -> str:
    """``"factored"``, ``"ggx"`` or ``"lambert"``: how *material* is lit by an environment."""
    if isinstance(material, FactoredBRDF):
        return "factored"
    if isinstance(material, GGXMaterial):
        return "ggx"
    if isinstance(material, LambertMaterial):
        return "lambert"
    raise InputError(f"environment lighting supports factored, Lambertian and split-sum GGX materials, "
                     f"not a {type(material).__name__} (fit it: brdfactor fit SOURCE)")


def env_wgsl(kind: str | None, taps: int = 1, diffuse: str = "layer", planar: bool = False,
             method: str = "lobe") -> str:
    """The WGSL pasted at ``{{ENV}}``: the stub for ``kind=None``, else the bindings,
    helpers and ``env_radiance`` of *kind* (a factored *planar* table: two textures;
    *method* ``"fis"``: the filtered importance sampling taps of :mod:`.fis`)."""
    if kind is None:
        return NO_ENV
    if kind == "lambert":
        return COMMON + "\n" + LAMBERT
    if kind == "ggx":
        return COMMON + "\n" + TABLE_BINDINGS + GGX
    if method == "fis":
        return COMMON + "\n" + TABLE_BINDINGS + FIS
    if diffuse not in ("layer", "sh") or taps not in TAP_OFFSETS:
        raise InputError(f"factored environment shading needs taps in {sorted(TAP_OFFSETS)} and diffuse "
                         f"'layer' or 'sh', got {taps!r}, {diffuse!r}")
    return COMMON + "\n" + TABLE_BINDINGS + _factored(taps, diffuse, planar and taps == 1)


def env_uniform(rotation: float, top_layer: int, sh_coefficients, shrink: float = 1.0) -> np.ndarray:
    """The ``EnvParams`` rows ``(11, 4)`` float32 (:data:`COMMON`)."""
    a = np.radians(float(rotation))
    rows = np.zeros((11, 4), np.float32)
    rows[0, :3] = np.cos(a), np.sin(a), float(top_layer)
    rows[1, 0] = shrink
    rows[2:, :3] = irradiance_coefficients(sh_coefficients)
    return rows
