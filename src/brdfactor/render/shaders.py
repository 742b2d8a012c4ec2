r"""WGSL sources of the renderer, generated for a material's layout and maps.

A :class:`~brdfactor.factor.FactoredBRDF` becomes two WGSL functions

.. math:: f(l, v) = \underbrace{\alpha \prod_{j:\ \pi_j = \omega_o} T_{t(j)}(m_{t(j)}(v))}_{\texttt{brdf\_view}(v)}
          \cdot \underbrace{\prod_{j:\ \pi_j \ne \omega_o} T_{t(j)}(m_{t(j)}(\pi_j(l, v)))}_{\texttt{brdf\_light}(l, v)}

so the factors read at the view direction are looked up once per pixel, not once
per light (as the 2001 paper's multi-pass renderer shares p(ωo) between lights).
Every lookup is ``textureSampleLevel`` on a linear, clamp-to-edge sampler, so the
texel-centre, bilinear and clamp arithmetic is the GPU's own — the arithmetic of
:mod:`brdfactor.factor.texture`.

Every generated shader, WGSL or GLSL, starts with :func:`shader_header`: the shared
helpers of ``render/<lang>/brdf_common.<lang>`` (the Rusinkiewicz difference vector of
:mod:`brdfactor.directions.rusinkiewicz`), then the map functions
``brdf_map_<name>(w, shrink)`` of the maps it reads — each map's shader twin, a class
attribute ``wgsl``/``glsl`` of its class in :mod:`brdfactor.factor.maps` (registered in
:data:`~brdfactor.factor.maps.MAPS`). The projections of
:data:`~brdfactor.factor.layout.PROJECTIONS` are computed from ``l`` and ``v`` by
:func:`projection_lines` (:data:`PROJECTION_EXPR`, :data:`PROJECTION_DEFS`).

With ``log8`` textures (``encoding="log8"``) the lookups filter 8-bit codes *u* of
:math:`\log T` and each function returns ``exp2(bias + Σ span₂·u)``
(:func:`log8_constants`): geometric interpolation, the model of a ``"log"``
FactoredBRDF.

Bindings of a material (bind group ``group``, default 1): ``binding 0`` the sampler,
``binding 1 + k`` texture *k* of the layout (``texture_2d<f32>``), ``binding 8`` the
uniform ``BrdfMaterial`` (:data:`MATERIAL_STRUCT`: α and the log8 constants), unless
they are baked in as constants (exported shaders, :mod:`brdfactor.render.export`).
"""
from __future__ import annotations

from functools import lru_cache
from importlib import resources

import numpy as np

from ..errors import InputError, unknown_choice
from ..factor.layout import PROJECTIONS
from ..factor.maps import MAPS, HemisphereMap
from ..factor.model import FactoredBRDF
from .materials import LambertMaterial, TabulatedMaterial

#: binding of the material uniform (α) inside the material's bind group
ALPHA_BINDING = 8
#: most textures a layout may have (bindings 1..7)
MAX_TEXTURES = 7
#: the material uniform of factored materials: α and the log8 decode parameters of
#: each texture (unused by linear encodings); :data:`MATERIAL_UNIFORM_BYTES` long
MATERIAL_STRUCT = f"""struct BrdfMaterial {{
    alpha: vec4<f32>,
    view_bias: vec4<f32>,
    light_bias: vec4<f32>,
    log2_span: array<vec4<f32>, {MAX_TEXTURES}>,
}};"""
MATERIAL_UNIFORM_BYTES = 16 * (3 + MAX_TEXTURES)
#: the shader languages; the library files of each are ``render/<lang>/<name>.<lang>``
SHADER_LANGS = ("wgsl", "glsl")
#: the variable each projection (:data:`~brdfactor.factor.layout.PROJECTIONS`) is read
#: from inside brdf_light / brdf_view: ``l`` = ωi, ``v`` = ωo, or a local of
#: :data:`PROJECTION_DEFS`
PROJECTION_EXPR = {"wi": "l", "wo": "v", "h": "h", "d": "d"}
#: the locals computed from ``l`` and ``v`` (same text in WGSL and GLSL): projection ->
#: (expression, the projections it reads), in the order they are defined
PROJECTION_DEFS = {"h": ("normalize(l + v)", ()), "d": ("brdf_difference_vector(l, h)", ("h",))}


@lru_cache(maxsize=None)
def source(name: str, lang: str = "wgsl") -> str:
    """Text of ``render/<lang>/<name>.<lang>`` (``lang`` one of :data:`SHADER_LANGS`)."""
    if lang not in SHADER_LANGS:
        raise unknown_choice("shader language", lang, SHADER_LANGS)
    return resources.files("brdfactor.render").joinpath(lang, f"{name}.{lang}").read_text("utf-8")


def _map_class(m):
    if isinstance(m, HemisphereMap):
        return type(m)
    if isinstance(m, type) and issubclass(m, HemisphereMap):
        return m
    return MAPS[m]


def map_functions(lang: str, maps=None) -> str:
    """The ``brdf_map_<name>(w, shrink)`` functions of *maps* (names, map classes or maps;
    default: every map of :data:`~brdfactor.factor.maps.MAPS`) in *lang*, one per map name
    in name order. Each is the map's own shader twin (``HemisphereMap.shader_twin``); a map
    without one raises :class:`~brdfactor.factor.maps.base.MissingShaderTwinError`."""
    classes = {}
    for m in (MAPS.choices if maps is None else maps):
        cls = _map_class(m)
        classes.setdefault(cls.map_name, cls)
    return "\n".join(classes[name].shader_twin(lang) for name in sorted(classes))


def shader_header(lang: str, maps=()) -> str:
    """The helper library a generated shader in *lang* starts with: the shared
    ``brdf_common.<lang>`` (the difference vector) and the map functions of *maps*
    (:func:`map_functions`; ``None``: every registered map)."""
    maps = list(MAPS.choices if maps is None else maps)
    lib = source("brdf_common", lang)
    return lib + ("\n" + map_functions(lang, maps) if maps else "")


def projection_lines(lang: str, projections) -> list:
    """The statements defining the locals (``h``, ``d``) that *projections* read, in
    *lang*, for a function body with ``l`` (ωi) and ``v`` (ωo) in scope."""
    need = set()

    def visit(p):
        if p not in PROJECTION_EXPR:
            raise unknown_choice("projection", p, PROJECTIONS)
        for q in PROJECTION_DEFS.get(p, ("", ()))[1]:
            visit(q)
        need.add(p)

    for p in projections:
        visit(p)
    decl = "let " if lang == "wgsl" else "vec3 "
    return [f"    {decl}{PROJECTION_EXPR[p]} = {expr};" for p, (expr, _) in PROJECTION_DEFS.items() if p in need]


def wgsl_float(x: float) -> str:
    """A float as a WGSL/GLSL literal (shortest float32 round trip, always with a point)."""
    s = f"{float(x):.9g}"
    if not any(c in s for c in ".en"):
        s += ".0"
    if "inf" in s or "nan" in s:
        raise InputError(f"cannot write {x!r} as a shader constant")
    return s


def factor_plan(brdf):
    """How the shader evaluates a factored BRDF.

    Returns
    -------
    dict
        ``view`` and ``light``: lists of ``(texture index, map name, shrink, projection)``
        for the factors read at ωo and at everything else; ``need_h``, ``need_d``.
    """
    layout = brdf.layout
    if layout.n_textures > MAX_TEXTURES:
        raise InputError(f"layout {layout.name} has {layout.n_textures} textures; the shader "
                         f"supports at most {MAX_TEXTURES}")
    view, light = [], []
    for proj, t in layout.factors:
        m = brdf.maps[t]
        item = (t, m.map_name, m.shrink, proj)
        (view if proj == "wo" else light).append(item)
    projs = {p for p, _ in layout.factors}
    return {"view": view, "light": light, "need_d": "d" in projs, "need_h": bool(projs & {"h", "d"}),
            "projections": tuple(p for p in PROJECTIONS if p in projs)}


def _sample(lang: str, t: int, map_name: str, shrink: float, proj: str) -> str:
    w = PROJECTION_EXPR[proj]
    st = f"brdf_map_{map_name}({w}, {wgsl_float(shrink)})"
    if lang == "wgsl":
        return f"textureSampleLevel(brdf_tex{t}, brdf_sampler, {st}, 0.0).rgb"
    return f"textureLod(brdf_tex{t}, {st}, 0.0).rgb"


def log8_constants(brdf, texture_format: str = "log8") -> dict:
    """The log decode constants of *brdf* in base 2, folded per shader function:
    ``view_bias``/``light_bias`` (3,) = :math:`\\log_2 e \\sum lo_t` over the factors
    read in ``brdf_view``/``brdf_light``; ``span2`` list of (3,) = :math:`\\log_2 e\\, span_t`
    per texture. Then ``brdf_view = α exp2(view_bias + Σ span2_t u_t)`` and likewise
    ``brdf_light`` — :func:`brdfactor.factor.texture.encode_log8` with one ``exp2`` per function.
    For ``texture_format="float16"`` (a log model's half-float textures hold log T itself)
    the biases are 0 and every span₂ is log₂ e."""
    log2e = 1.0 / np.log(2.0)
    if texture_format == "float16":
        n = brdf.layout.n_textures
        return {"view_bias": np.zeros(3), "light_bias": np.zeros(3), "span2": [np.full(3, log2e)] * n}
    logs = brdf.log8()
    plan = factor_plan(brdf)
    bias = {k: log2e * sum((logs[it[0]][1] for it in plan[k]), np.zeros(3)) for k in ("view", "light")}
    return {"view_bias": bias["view"], "light_bias": bias["light"],
            "span2": [log2e * span for _, _, span in logs]}


class UniformLog8:
    """log8 constants read from the renderer's material uniform (:data:`MATERIAL_STRUCT`)."""

    def bias(self, kind: str) -> str:
        return f"brdf_material.{kind}_bias.rgb"

    def span(self, t: int) -> str:
        return f"brdf_material.log2_span[{t}].rgb"


class ConstantLog8:
    """log8 constants baked into the shader text (exported shaders)."""

    def __init__(self, brdf, lang: str = "wgsl", texture_format: str = "log8"):
        self.c = log8_constants(brdf, texture_format)
        self.v3 = "vec3<f32>" if lang == "wgsl" else "vec3"

    def _vec(self, x) -> str:
        return f"{self.v3}({', '.join(wgsl_float(v) for v in x)})"

    def bias(self, kind: str) -> str:
        return self._vec(self.c[f"{kind}_bias"])

    def span(self, t: int) -> str:
        return self._vec(self.c["span2"][t])


def factored_functions(brdf, *, lang: str = "wgsl", alpha_expr: str = "brdf_material.alpha.rgb",
                       encoding: str = "linear", log_params=None) -> str:
    """``brdf_view(v)`` and ``brdf_light(l, v)`` of a factored BRDF in WGSL or GLSL.

    ``encoding="linear"`` (``unorm8``, ``float16``): the product of the filtered texels.
    ``encoding="log8"``: each lookup filters the 8-bit codes *u*; a function returns
    ``exp2(bias + Σ span2_t u_t)`` (:func:`log8_constants`); ``log_params`` gives the
    expressions of the constants (default :class:`UniformLog8`, the material uniform).
    """
    log_params = log_params or UniformLog8()
    if encoding not in ("linear", "log8"):
        raise unknown_choice("shader encoding", encoding, ["linear", "log8"])
    plan = factor_plan(brdf)
    if lang == "wgsl":
        v3, sig_v, sig_l, decl = "vec3<f32>", "fn brdf_view(v: vec3<f32>) -> vec3<f32>", \
            "fn brdf_light(l: vec3<f32>, v: vec3<f32>) -> vec3<f32>", "var"
    else:
        v3, sig_v, sig_l, decl = "vec3", "vec3 brdf_view(vec3 v)", "vec3 brdf_light(vec3 l, vec3 v)", "vec3"

    def body(kind, scale):
        items = plan[kind]
        if encoding == "linear":
            return ([f"    {decl} f = {scale or f'{v3}(1.0)'};"]
                    + [f"    f = f * {_sample(lang, *it)};" for it in items] + ["    return f;"])
        out = [f"    {decl} g = {log_params.bias(kind)};"]
        out += [f"    g = g + {log_params.span(it[0])} * {_sample(lang, *it)};" for it in items]
        return out + [f"    return {scale} * exp2(g);" if scale else "    return exp2(g);"]

    out = [sig_v + " {"] + body("view", alpha_expr) + ["}", "", sig_l + " {"]
    out += projection_lines(lang, plan["projections"])
    out += body("light", None) + ["}"]
    return "\n".join(out) + "\n"


def factored_bindings_wgsl(brdf, *, group: int = 1, alpha_uniform: bool = True) -> str:
    """The sampler/texture (and α uniform) declarations of a factored material."""
    lines = [f"@group({group}) @binding(0) var brdf_sampler: sampler;"]
    for t in range(brdf.layout.n_textures):
        name = brdf.layout.texture_names[t]
        lines.append(f"@group({group}) @binding({1 + t}) var brdf_tex{t}: texture_2d<f32>;  // {name}")
    if alpha_uniform:
        lines = MATERIAL_STRUCT.splitlines() + [""] + lines
        lines.append(f"@group({group}) @binding({ALPHA_BINDING}) var<uniform> brdf_material: BrdfMaterial;")
    return "\n".join(lines) + "\n"


def shader_encoding(material, texture_format: str) -> str:
    """The shader's texel arithmetic for *material* in *texture_format*: ``"log8"`` (decode
    and exponentiate, :func:`log8_constants`) for a ``"log"`` FactoredBRDF, else ``"linear"``.
    Raises InputError when the format cannot store the model (``FactoredBRDF.check_format``)."""
    if not isinstance(material, FactoredBRDF):
        return "linear"
    material.check_format(texture_format)
    return "log8" if material.interpolation == "log" else "linear"


def material_wgsl(material, encoding: str = "linear") -> str:
    """WGSL defining ``brdf_view``/``brdf_light`` (and bindings) for a renderer material."""
    if isinstance(material, LambertMaterial):
        return source("lambert")
    if isinstance(material, TabulatedMaterial):
        return source("tabulated")
    return factored_bindings_wgsl(material) + "\n" + factored_functions(material, encoding=encoding)


def material_maps(material) -> list:
    """The hemisphere maps a renderer material's shader reads (none for Lambert/tabulated)."""
    if isinstance(material, (LambertMaterial, TabulatedMaterial)):
        return []
    return list(material.maps)


def scene_wgsl(material, encoding: str = "linear") -> str:
    """The whole shader module (vertex, shading, G-buffer) for *material*."""
    brdf = shader_header("wgsl", material_maps(material)) + "\n" + material_wgsl(material, encoding)
    return source("scene").replace("{{BRDF}}", brdf)


def material_key(material, encoding: str = "linear") -> tuple:
    """Materials with equal keys share a shader (and pipeline)."""
    if isinstance(material, LambertMaterial):
        return ("lambert",)
    if isinstance(material, TabulatedMaterial):
        return ("tabulated",)
    return ("factored", encoding, material.layout.factors, tuple((m.map_name, m.shrink) for m in material.maps))


#: the comment on log8 textures at the top of an exported shader
LOG8_COMMENT = ("// Textures: log8 — 8-bit codes u of log(texel), upload as rgba8unorm (NOT sRGB);\n"
                "// the lookup decodes exp(lo + span * u) after filtering (constants below).\n")


def standalone_wgsl(brdf, *, group: int = 0, encoding: str = "linear", texture_format: str = "log8") -> str:
    """A drop-in WGSL file: bindings, helpers, and ``brdf_factored(l, v) -> vec3<f32>``
    with α (and, for ``encoding="log8"``, the decode constants of *texture_format*) baked
    in as constants (written by :func:`brdfactor.render.export.export_wgsl`)."""
    alpha = ", ".join(wgsl_float(a) for a in brdf.alpha)
    head = (f"// Factored BRDF {brdf.name!r}: layout {brdf.layout.name}, maps "
            f"{', '.join(m.spec() for m in brdf.maps)}\n"
            "// f(l, v) = alpha * prod_j T_j(map_j(projection_j(l, v))), McCool, Ang & Ahmad 2001.\n"
            "// l toward the light, v toward the viewer, unit, in the local frame\n"
            "// (x tangent, y bitangent = cross(normal, tangent), z normal). No cosine factor.\n"
            "// Sampler: linear min/mag filtering, clamp-to-edge; textures without mipmaps.\n"
            + (LOG8_COMMENT if encoding == "log8" else "") + "\n")
    body = factored_functions(brdf, alpha_expr=f"vec3<f32>({alpha})", encoding=encoding,
                              log_params=ConstantLog8(brdf, "wgsl", texture_format) if encoding == "log8" else None)
    main = ("\n// f in 1/sr, RGB; 0 when l or v is below the horizon (l.z <= 0 or v.z <= 0).\n"
            "fn brdf_factored(l: vec3<f32>, v: vec3<f32>) -> vec3<f32> {\n"
            "    if (l.z <= 0.0 || v.z <= 0.0) {\n"
            "        return vec3<f32>(0.0);\n"
            "    }\n"
            "    return brdf_view(v) * brdf_light(l, v);\n"
            "}\n")
    return head + factored_bindings_wgsl(brdf, group=group, alpha_uniform=False) + "\n" + \
        shader_header("wgsl", brdf.maps) + "\n" + body + main

