// Plain Lambertian shading, f = albedo / pi (held in alpha): the baseline of the
// render benchmark (no texture lookup at all).

struct BrdfMaterial {
    alpha: vec4<f32>,
};

@group(1) @binding(16) var<uniform> brdf_material: BrdfMaterial;

struct BrdfView {
    f: vec3<f32>,
};

fn brdf_view(v: vec3<f32>) -> BrdfView {
    return BrdfView(brdf_material.alpha.rgb);
}

fn brdf_light(l: vec3<f32>, v: vec3<f32>, fv: BrdfView) -> vec3<f32> {
    return fv.f;
}
