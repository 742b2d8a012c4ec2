// Forward shading of a mesh and its G-buffer pass (brdfactor.render.renderer).
//
//   L = sum_k I_k f(l_k, v) max(n.l_k, 0)      (point lights: I_k / d_k^2)
//       + env_radiance(...)                      (an environment, when one is bound)
//
// with l, v in the local frame (t, b = n x t, n) of the pixel; 0 when v.z <= 0 or
// l.z <= 0 (the horizon rule of BRDFSource). The BRDF is split into a view part
// fv = brdf_view(v) (alpha and every factor read at wo, per product term, hoisted out
// of the light loop) and brdf_light(l, v, fv) (kd + the rest); both are generated per
// material (brdfactor.render.shaders) and pasted at the BRDF marker below. Display colour = srgb(tonemap(exposure * L)), exactly
// brdfactor.render.scene.tonemap.

struct Frame {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // x: exposure
    params: vec4<f32>,
    // x: number of lights, y: tone map (0 reinhard, 1 clamp)
    flags: vec4<u32>,
};

struct Light {
    // xyz: position (point, w = 1) or unit direction toward the light (w = 0)
    position: vec4<f32>,
    intensity: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> lights: array<Light>;

// The number of lights: a pipeline constant, so that the driver can unroll the light loop
// (brdfactor.render.renderer specialises the shading pipeline to each frame's light count,
// up to renderer.SPECIALISED_LIGHTS); DYNAMIC_LIGHTS, the default, reads it from the frame.
const DYNAMIC_LIGHTS: u32 = 4294967295u;
override LIGHTS: u32 = DYNAMIC_LIGHTS;

fn light_count() -> u32 {
    if (LIGHTS == DYNAMIC_LIGHTS) {
        return frame.flags.x;
    }
    return LIGHTS;
}

struct VsIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec3<f32>,
};

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec3<f32>,
};

@vertex
fn vs_main(inp: VsIn) -> VsOut {
    var o: VsOut;
    o.clip = frame.view_proj * vec4<f32>(inp.position, 1.0);
    o.world = inp.position;
    o.normal = inp.normal;
    o.tangent = inp.tangent;
    return o;
}

struct Surface {
    p: vec3<f32>,
    n: vec3<f32>,
    t: vec3<f32>,
    b: vec3<f32>,
};

// The per-pixel frame, the convention of render.scene.GBuffer: perspective-correct
// interpolation of the vertex attributes, n normalised, t Gram-Schmidt
// orthogonalised against n and normalised, b = cross(n, t).
fn surface(o: VsOut) -> Surface {
    var s: Surface;
    s.p = o.world;
    s.n = normalize(o.normal);
    s.t = normalize(o.tangent - s.n * dot(s.n, o.tangent));
    s.b = cross(s.n, s.t);
    return s;
}

{{BRDF}}

// The environment's part of the radiance (brdfactor.render.ibl.shading): 0 without one.
{{ENV}}

fn srgb_encode(c: vec3<f32>) -> vec3<f32> {
    let x = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    let hi = 1.055 * pow(x, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, 12.92 * x, x <= vec3<f32>(0.0031308));
}

fn tonemap(radiance: vec3<f32>) -> vec3<f32> {
    let x = radiance * frame.params.x;
    if (frame.flags.y == 0u) {
        return srgb_encode(x / (1.0 + x));
    }
    return srgb_encode(min(x, vec3<f32>(1.0)));
}

fn shade(s: Surface) -> vec3<f32> {
    let vw = normalize(frame.eye.xyz - s.p);
    let v = vec3<f32>(dot(vw, s.t), dot(vw, s.b), dot(vw, s.n));
    var radiance = vec3<f32>(0.0);
    if (v.z <= 0.0) {
        return radiance;
    }
    // the view part of the BRDF, for the point lights (none: skipped; zero-initialised)
    let n_lights = light_count();
    var fv: BrdfView;
    if (n_lights > 0u) {
        fv = brdf_view(v);
    }
    radiance = env_radiance(s, v, vw, fv);
    for (var k = 0u; k < n_lights; k = k + 1u) {
        let light = lights[k];
        var lw = light.position.xyz;
        var e = light.intensity.xyz;
        if (light.position.w > 0.5) {
            let dl = light.position.xyz - s.p;
            let d2 = dot(dl, dl);
            lw = dl / sqrt(d2);
            e = e / d2;
        }
        let l = vec3<f32>(dot(lw, s.t), dot(lw, s.b), dot(lw, s.n));
        if (l.z > 0.0) {
            radiance = radiance + e * brdf_light(l, v, fv) * l.z;
        }
    }
    return radiance;
}

struct ShadeOut {
    @location(0) hdr: vec4<f32>,
    @location(1) display: vec4<f32>,
};

@fragment
fn fs_shade(o: VsOut) -> ShadeOut {
    let radiance = shade(surface(o));
    var out: ShadeOut;
    out.hdr = vec4<f32>(radiance, 1.0);
    out.display = vec4<f32>(tonemap(radiance), 1.0);
    return out;
}

struct GOut {
    @location(0) position: vec4<f32>,
    @location(1) normal: vec4<f32>,
    @location(2) tangent: vec4<f32>,
};

@fragment
fn fs_gbuffer(o: VsOut) -> GOut {
    let s = surface(o);
    var g: GOut;
    g.position = vec4<f32>(s.p, 1.0);
    g.normal = vec4<f32>(s.n, 1.0);
    g.tangent = vec4<f32>(s.t, 1.0);
    return g;
}
