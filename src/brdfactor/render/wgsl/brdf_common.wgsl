// The shared helpers of every generated shader: the half/difference frame, ported
// line by line from brdfactor.directions.rusinkiewicz (float32 here). The hemisphere
// maps brdf_map_<name>(w, shrink) follow this file in a generated shader: each is the
// `wgsl` twin on its class in brdfactor.factor.maps (brdfactor.render.shaders.shader_header).
// All directions are unit vectors in the local frame (x tangent, y bitangent, z normal).

// Rusinkiewicz (1998) difference vector d = R_y(-theta_h) R_z(-phi_h) wi, with
// cos/sin of theta_h and phi_h taken from h itself (cos theta_h = h.z,
// sin theta_h = |h.xy|, (cos, sin) phi_h = h.xy / |h.xy|, phi_h = 0 at the pole):
// algebraically the arccos/arctan2 form of directions.rusinkiewicz, without the
// float32 loss of arccos near the pole.
fn brdf_difference_vector(wi: vec3<f32>, h: vec3<f32>) -> vec3<f32> {
    let rho = length(h.xy);
    var cp = 1.0;
    var sp = 0.0;
    if (rho > 0.0) {
        cp = h.x / rho;
        sp = h.y / rho;
    }
    // R_z(-phi_h)
    let a = vec3<f32>(cp * wi.x + sp * wi.y, -sp * wi.x + cp * wi.y, wi.z);
    // R_y(-theta_h)
    let ct = h.z;
    let st = rho;
    return vec3<f32>(ct * a.x - st * a.z, a.y, st * a.x + ct * a.z);
}
