"""GLSL export of a factored BRDF: the WGSL shader's twin for OpenGL / Vulkan engines.

The generated ``brdf_factored(vec3 l, vec3 v)`` is built from the same factor plan as
the WGSL shader (:func:`brdfactor.render.shaders.factor_plan`) and the same header
generator (:func:`brdfactor.render.shaders.shader_header`): the shared helpers of
``glsl/brdf_common.glsl`` (the twin of ``wgsl/brdf_common.wgsl``) and each map's
``glsl`` twin from :mod:`brdfactor.factor.maps`. Textures are combined image samplers
(``layout(binding = k) uniform sampler2D``), valid in GLSL 4.20+ and Vulkan GLSL.
"""
from __future__ import annotations

from pathlib import Path

from .._io import write_text_atomic
from .export import export_encoding, readme_text, write_textures
from .shaders import LOG8_COMMENT, ConstantParams, factored_functions, model_comment, shader_header


def standalone_glsl(brdf, encoding: str = "linear") -> str:
    """GLSL (no ``#version`` line) declaring the samplers and ``brdf_factored(l, v)``."""
    head = (f"// Factored BRDF {brdf.name!r}: layout {brdf.layout.name}, maps "
            f"{', '.join(m.spec() for m in brdf.maps)}\n"
            + model_comment(brdf) +
            "// l toward the light, v toward the viewer, unit, local frame (x tangent,\n"
            "// y bitangent = cross(normal, tangent), z normal). No cosine factor.\n"
            "// Samplers: linear min/mag filtering, clamp-to-edge, no mipmaps.\n"
            + (LOG8_COMMENT if encoding == "log8" else "") + "\n")
    decl = "".join(f"layout(binding = {t}) uniform sampler2D brdf_tex{t};  // {name}\n"
                   for t, name in enumerate(brdf.layout.texture_names))
    body = factored_functions(brdf, lang="glsl", encoding=encoding,
                              params=ConstantParams(brdf, "glsl", encoding=encoding))
    main = ("\n// f in 1/sr, RGB; 0 when l or v is below the horizon.\n"
            "vec3 brdf_factored(vec3 l, vec3 v) {\n"
            "    if (l.z <= 0.0 || v.z <= 0.0) {\n"
            "        return vec3(0.0);\n"
            "    }\n"
            "    return brdf_light(l, v, brdf_view(v));\n"
            "}\n")
    return head + decl + "\n" + shader_header("glsl", brdf.maps) + "\n" + body + main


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
    out_dir = Path(out_dir)
    files = write_textures(brdf, out_dir, formats=formats, encoding=encoding)
    write_text_atomic(out_dir / "brdf_factored.glsl", standalone_glsl(brdf, encoding))
    write_text_atomic(out_dir / "example.frag", example_fragment(brdf, encoding))
    readme = readme_text(brdf, "glsl", "brdf_factored.glsl", ["example.frag"] + files, first_binding=0,
                         encoding=encoding)
    write_text_atomic(out_dir / "README.md", readme)
    return ["brdf_factored.glsl", "example.frag", "README.md"] + files
