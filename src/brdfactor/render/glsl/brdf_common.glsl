// The shared helpers of every generated shader: the half/difference frame
// (brdfactor.directions.rusinkiewicz), the twin of wgsl/brdf_common.wgsl. The
// hemisphere maps brdf_map_<name>(w, shrink) follow this file in a generated shader:
// each is the `glsl` twin on its class in brdfactor.factor.maps.
// Local frame: x tangent, y bitangent, z normal.
vec3 brdf_difference_vector(vec3 wi, vec3 h) {
    float rho = length(h.xy);
    float cp = 1.0;
    float sp = 0.0;
    if (rho > 0.0) {
        cp = h.x / rho;
        sp = h.y / rho;
    }
    vec3 a = vec3(cp * wi.x + sp * wi.y, -sp * wi.x + cp * wi.y, wi.z);
    return vec3(h.z * a.x - rho * a.z, a.y, rho * a.x + h.z * a.z);
}
