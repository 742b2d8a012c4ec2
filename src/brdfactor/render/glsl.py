"""GLSL export of a factored BRDF: the WGSL shader's twin for OpenGL / Vulkan engines.

The generated ``brdf_factored(vec3 l, vec3 v)`` is built from the same factor plan as
the WGSL shader (:func:`brdfactor.render.shaders.factor_plan`), with the hemisphere
maps and the Rusinkiewicz difference vector ported line for line from
``wgsl/brdf_common.wgsl``. Textures are combined image samplers
(``layout(binding = k) uniform sampler2D``), valid in GLSL 4.20+ and Vulkan GLSL.
"""
from __future__ import annotations

from pathlib import Path

from .export import export_encoding, readme_text, write_textures
from .shaders import LOG8_COMMENT, ConstantLog8, factored_functions, wgsl_float

GLSL_COMMON = """\
// Hemisphere maps and the half/difference frame (brdfactor.factor.maps,
// brdfactor.directions.rusinkiewicz). Local frame: x tangent, y bitangent, z normal.
vec2 brdf_map_parabolic(vec3 w, float shrink) {
    return 0.5 + 0.5 * shrink * w.xy / (1.0 + w.z);
}

vec2 brdf_map_orthographic(vec3 w, float shrink) {
    return 0.5 + 0.5 * shrink * w.xy;
}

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
"""


def standalone_glsl(brdf, encoding: str = "linear") -> str:
    """GLSL (no ``#version`` line) declaring the samplers and ``brdf_factored(l, v)``."""
    alpha = ", ".join(wgsl_float(a) for a in brdf.alpha)
    head = (f"// Factored BRDF {brdf.name!r}: layout {brdf.layout.name}, maps "
            f"{', '.join(m.spec() for m in brdf.maps)}\n"
            "// f(l, v) = alpha * prod_j T_j(map_j(projection_j(l, v))), McCool, Ang & Ahmad 2001.\n"
            "// l toward the light, v toward the viewer, unit, local frame (x tangent,\n"
            "// y bitangent = cross(normal, tangent), z normal). No cosine factor.\n"
            "// Samplers: linear min/mag filtering, clamp-to-edge, no mipmaps.\n"
            + (LOG8_COMMENT if encoding == "log8" else "") + "\n")
    decl = "".join(f"layout(binding = {t}) uniform sampler2D brdf_tex{t};  // {name}\n"
                   for t, name in enumerate(brdf.layout.texture_names))
    body = factored_functions(brdf, lang="glsl", alpha_expr=f"vec3({alpha})", encoding=encoding,
                              log_params=ConstantLog8(brdf, "glsl") if encoding == "log8" else None)
    main = ("\n// f in 1/sr, RGB; 0 when l or v is below the horizon.\n"
            "vec3 brdf_factored(vec3 l, vec3 v) {\n"
            "    if (l.z <= 0.0 || v.z <= 0.0) {\n"
            "        return vec3(0.0);\n"
            "    }\n"
            "    return brdf_view(v) * brdf_light(l, v);\n"
            "}\n")
    return head + decl + "\n" + GLSL_COMMON + "\n" + body + main


EXAMPLE_MAIN = """
// Example use: a fragment shader lit by one light, frame vectors interpolated.
layout(location = 0) in vec3 in_light;   // toward the light, world space
layout(location = 1) in vec3 in_view;    // toward the viewer, world space
layout(location = 2) in vec3 in_normal;
layout(location = 3) in vec3 in_tangent;
layout(location = 0) out vec4 out_color;

void main() {
    vec3 n = normalize(in_normal);
    vec3 t = normalize(in_tangent - n * dot(n, in_tangent));
    vec3 b = cross(n, t);
    vec3 lw = normalize(in_light);
    vec3 vw = normalize(in_view);
    vec3 l = vec3(dot(lw, t), dot(lw, b), dot(lw, n));
    vec3 v = vec3(dot(vw, t), dot(vw, b), dot(vw, n));
    out_color = vec4(brdf_factored(l, v) * max(l.z, 0.0), 1.0);
}
"""


def example_fragment(brdf, encoding: str = "linear") -> str:
    """A complete ``#version 450`` fragment shader using :func:`standalone_glsl`."""
    return "#version 450\n\n" + standalone_glsl(brdf, encoding) + EXAMPLE_MAIN


def export_glsl(brdf, out_dir, *, formats=("png", "npy"), encoding: str | None = None) -> list:
    """Write ``brdf_factored.glsl``, ``example.frag``, the textures and ``README.md``
    (textures and shader in *encoding*: ``"log8"`` or ``"linear"``; default the model's own)."""
    encoding = export_encoding(brdf, encoding, formats)
    from .._io import write_text_atomic

    out_dir = Path(out_dir)
    files = write_textures(brdf, out_dir, formats=formats, encoding=encoding)
    write_text_atomic(out_dir / "brdf_factored.glsl", standalone_glsl(brdf, encoding))
    write_text_atomic(out_dir / "example.frag", example_fragment(brdf, encoding))
    readme = readme_text(brdf, "glsl", "brdf_factored.glsl", ["example.frag"] + files, first_binding=0,
                         encoding=encoding)
    write_text_atomic(out_dir / "README.md", readme)
    return ["brdf_factored.glsl", "example.frag", "README.md"] + files
