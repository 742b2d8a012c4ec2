// A tabulated isotropic BRDF in Rusinkiewicz coordinates (the MERL layout,
// Matusik et al. 2003): a 3-D texture of 180 (phi_d) x 90 (theta_d) x 90 (theta_h)
// RGB texels, bin centres at texel centres:
//   u = phi_d / pi (phi_d folded to [0, pi), repeat), v = theta_d / (pi/2),
//   w = sqrt(theta_h / (pi/2))  (MERL's square-root spacing of theta_h),
// trilinear filtering by the GPU.

struct BrdfMaterial {
    alpha: vec4<f32>,
};

@group(1) @binding(0) var brdf_sampler: sampler;
@group(1) @binding(1) var brdf_table: texture_3d<f32>;
@group(1) @binding(16) var<uniform> brdf_material: BrdfMaterial;

struct BrdfView {
    scale: vec3<f32>,
};

fn brdf_view(v: vec3<f32>) -> BrdfView {
    return BrdfView(brdf_material.alpha.rgb);
}

fn brdf_light(l: vec3<f32>, v: vec3<f32>, fv: BrdfView) -> vec3<f32> {
    let pi = 3.14159265358979324;
    let h = normalize(l + v);
    let d = brdf_difference_vector(l, h);
    let theta_h = atan2(length(h.xy), h.z);
    let theta_d = atan2(length(d.xy), d.z);
    var phi_d = atan2(d.y, d.x);
    if (phi_d < 0.0) {
        phi_d = phi_d + pi;
    }
    let uvw = vec3<f32>(phi_d / pi, theta_d / (0.5 * pi), sqrt(theta_h / (0.5 * pi)));
    return fv.scale * textureSampleLevel(brdf_table, brdf_sampler, uvw, 0.0).rgb;
}
