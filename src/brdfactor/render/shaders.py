r"""WGSL sources of the renderer, generated for a material's layout and maps.

A :class:`~brdfactor.factor.FactoredBRDF` becomes, per product term *k*, two WGSL functions

.. math:: f_k(l, v) = \underbrace{\alpha_k \prod_{j \in J_k:\ \pi_j = \omega_o} T_{t(j)}(m_{t(j)}(v))}_{\texttt{brdf\_view\_k}(v)}
          \cdot \underbrace{\prod_{j \in J_k:\ \pi_j \ne \omega_o} T_{t(j)}(m_{t(j)}(\pi_j(l, v)))}_{\texttt{brdf\_light\_k}(l, v)}

and the interface every material shader provides to the scene shader:
``brdf_view(v) -> BrdfView`` (a struct of the per-pixel view parts, one per term) and
``brdf_light(l, v, fv) -> vec3`` :math:`= k_d + \sum_k fv_k \cdot \texttt{brdf\_light\_k}(l, v)`,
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
``binding 1 + k`` texture *k* of the layout (``texture_2d<f32>``), ``binding 16`` the
uniform ``BrdfMaterial`` (:data:`MATERIAL_STRUCT`: α per term, kd and the log8 constants), unless
they are baked in as constants (exported shaders, :mod:`brdfactor.render.export`).
"""
from __future__ import annotations

from functools import lru_cache
from importlib import resources

import numpy as np

from ..errors import InputError, unknown_choice
from ..factor.layout import PROJECTIONS
from ..factor.layouts import MAX_TERMS
from ..factor.maps import MAPS, HemisphereMap
from ..factor.model import FactoredBRDF
from .ibl.shading import env_wgsl
from .materials import LambertMaterial, TabulatedMaterial

#: binding of the material uniform (α) inside the material's bind group
ALPHA_BINDING = 16
#: most textures a layout may have (bindings 1..9: three terms of three textures, e.g. pqpd+pqpd+pqpd)
MAX_TEXTURES = 9
#: the material uniform of factored materials: α and the log8 biases of each term, kd,
#: and the log8 decode span of each texture (unused by linear encodings);
#: :data:`MATERIAL_UNIFORM_BYTES` long, its vec4 rows at :data:`UNIFORM_ROWS`
MATERIAL_STRUCT = f"""struct BrdfMaterial {{
    alpha: array<vec4<f32>, {MAX_TERMS}>,
    view_bias: array<vec4<f32>, {MAX_TERMS}>,
    light_bias: array<vec4<f32>, {MAX_TERMS}>,
    kd: vec4<f32>,
    log2_span: array<vec4<f32>, {MAX_TEXTURES}>,
}};"""
#: the first vec4 row of each field of :data:`MATERIAL_STRUCT`
UNIFORM_ROWS = {"alpha": 0, "view_bias": MAX_TERMS, "light_bias": 2 * MAX_TERMS, "kd": 3 * MAX_TERMS,
                "log2_span": 3 * MAX_TERMS + 1}
MATERIAL_UNIFORM_BYTES = 16 * (3 * MAX_TERMS + 1 + MAX_TEXTURES)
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
        ``terms``: one dict per product term, with ``view`` and ``light`` (lists of
        ``(texture index, map name, shrink, projection)`` for the factors read at ωo and
        at everything else) and ``projections`` (those its ``brdf_light_k`` reads);
        ``need_h``, ``need_d``, ``projections`` over all terms; ``kd``: whether the
        shader adds the diffuse term.
    """
    layout = brdf.layout
    if layout.n_textures > MAX_TEXTURES:
        raise InputError(f"layout {layout.name} has {layout.n_textures} textures; the shader "
                         f"supports at most {MAX_TEXTURES}")
    if layout.n_terms > MAX_TERMS:
        raise InputError(f"layout {layout.name} has {layout.n_terms} terms; the shader supports at most {MAX_TERMS}")
    terms = [{"view": [], "light": []} for _ in range(layout.n_terms)]
    for (proj, t), k in zip(layout.factors, layout.term_of_factor()):
        m = brdf.maps[t]
        terms[k]["view" if proj == "wo" else "light"].append((t, m.map_name, m.shrink, proj))
    for term in terms:
        used = {it[3] for it in term["light"]}
        term["projections"] = tuple(p for p in PROJECTIONS if p in used)
    projs = {p for p, _ in layout.factors}
    return {"terms": terms, "need_d": "d" in projs, "need_h": bool(projs & {"h", "d"}),
            "projections": tuple(p for p in PROJECTIONS if p in projs), "kd": bool(brdf.has_kd)}


def _sample(lang: str, t: int, map_name: str, shrink: float, proj: str) -> str:
    w = PROJECTION_EXPR[proj]
    st = f"brdf_map_{map_name}({w}, {wgsl_float(shrink)})"
    if lang == "wgsl":
        return f"textureSampleLevel(brdf_tex{t}, brdf_sampler, {st}, 0.0).rgb"
    return f"textureLod(brdf_tex{t}, {st}, 0.0).rgb"


def log8_constants(brdf, texture_format: str = "log8") -> dict:
    """The log decode constants of *brdf* in base 2, folded per shader function:
    ``view_bias``/``light_bias`` lists (one per term) of (3,) = :math:`\\log_2 e \\sum lo_t`
    over the factors read in ``brdf_view_k``/``brdf_light_k``; ``span2`` list of (3,) =
    :math:`\\log_2 e\\, span_t` per texture. Then ``brdf_view_k = α_k exp2(view_bias_k + Σ
    span2_t u_t)`` and likewise ``brdf_light_k`` — :func:`brdfactor.factor.texture.encode_log8`
    with one ``exp2`` per function. For ``texture_format="float16"`` (a log model's
    half-float textures hold log T itself) the biases are 0 and every span₂ is log₂ e."""
    log2e = 1.0 / np.log(2.0)
    n_terms = brdf.layout.n_terms
    if texture_format == "float16":
        n = brdf.layout.n_textures
        return {"view_bias": [np.zeros(3)] * n_terms, "light_bias": [np.zeros(3)] * n_terms,
                "span2": [np.full(3, log2e)] * n}
    logs = brdf.log8()
    terms = factor_plan(brdf)["terms"]
    bias = {kind: [log2e * sum((logs[it[0]][1] for it in term[kind]), np.zeros(3)) for term in terms]
            for kind in ("view", "light")}
    return {"view_bias": bias["view"], "light_bias": bias["light"],
            "span2": [log2e * span for _, _, span in logs]}


class UniformParams:
    """α, kd and the log8 constants read from the renderer's material uniform (:data:`MATERIAL_STRUCT`)."""

    def alpha(self, k: int) -> str:
        return f"brdf_material.alpha[{k}].rgb"

    def kd(self) -> str:
        return "brdf_material.kd.rgb"

    def bias(self, kind: str, k: int = 0) -> str:
        return f"brdf_material.{kind}_bias[{k}].rgb"

    def span(self, t: int) -> str:
        return f"brdf_material.log2_span[{t}].rgb"


class ConstantParams:
    """α, kd and (``encoding="log8"``) the log8 constants baked into the shader text (exported shaders)."""

    def __init__(self, brdf, lang: str = "wgsl", texture_format: str = "log8", encoding: str = "log8"):
        self.brdf = brdf
        self.c = log8_constants(brdf, texture_format) if encoding == "log8" else None
        self.v3 = "vec3<f32>" if lang == "wgsl" else "vec3"

    def _vec(self, x) -> str:
        return f"{self.v3}({', '.join(wgsl_float(v) for v in x)})"

    def alpha(self, k: int) -> str:
        return self._vec(self.brdf.alphas[k])

    def kd(self) -> str:
        return self._vec(self.brdf.kd)

    def bias(self, kind: str, k: int = 0) -> str:
        return self._vec(self.c[f"{kind}_bias"][k])

    def span(self, t: int) -> str:
        return self._vec(self.c["span2"][t])


#: the function signatures of a factored material, per shader language ({k}: the term)
SIGNATURES = {
    "wgsl": {"view_k": "fn brdf_view_{k}(v: vec3<f32>) -> vec3<f32>",
             "light_k": "fn brdf_light_{k}(l: vec3<f32>, v: vec3<f32>) -> vec3<f32>",
             "view": "fn brdf_view(v: vec3<f32>) -> BrdfView",
             "light": "fn brdf_light(l: vec3<f32>, v: vec3<f32>, fv: BrdfView) -> vec3<f32>",
             "member": "    t{k}: vec3<f32>,", "v3": "vec3<f32>", "decl": "var"},
    "glsl": {"view_k": "vec3 brdf_view_{k}(vec3 v)", "light_k": "vec3 brdf_light_{k}(vec3 l, vec3 v)",
             "view": "BrdfView brdf_view(vec3 v)", "light": "vec3 brdf_light(vec3 l, vec3 v, BrdfView fv)",
             "member": "    vec3 t{k};", "v3": "vec3", "decl": "vec3"},
}


def _term_body(lang, encoding, params, term, kind, k):
    """The statements of ``brdf_view_k`` (*kind* "view", scaled by α_k) or ``brdf_light_k``."""
    sig = SIGNATURES[lang]
    items, scale = term[kind], (params.alpha(k) if kind == "view" else None)
    if encoding == "linear":
        return ([f"    {sig['decl']} f = {scale or sig['v3'] + '(1.0)'};"]
                + [f"    f = f * {_sample(lang, *it)};" for it in items] + ["    return f;"])
    out = [f"    {sig['decl']} g = {params.bias(kind, k)};"]
    out += [f"    g = g + {params.span(it[0])} * {_sample(lang, *it)};" for it in items]
    return out + [f"    return {scale} * exp2(g);" if scale else "    return exp2(g);"]


def factored_functions(brdf, *, lang: str = "wgsl", encoding: str = "linear", params=None) -> str:
    """The shader functions of a factored BRDF in WGSL or GLSL: ``brdf_view_k(v)`` and
    ``brdf_light_k(l, v)`` per term *k*, the struct ``BrdfView``, and the material interface
    ``brdf_view(v) -> BrdfView``, ``brdf_light(l, v, fv) = kd + Σ_k fv.tk · brdf_light_k(l, v)``
    (module docstring).

    ``encoding="linear"`` (``unorm8``, ``float16``): the product of the filtered texels.
    ``encoding="log8"``: each lookup filters the 8-bit codes *u*; a function returns
    ``exp2(bias + Σ span2_t u_t)`` (:func:`log8_constants`). ``params`` gives the expressions
    of α, kd and the log8 constants (default :class:`UniformParams`, the material uniform;
    :class:`ConstantParams` bakes them in).
    """
    params = params or UniformParams()
    if encoding not in ("linear", "log8"):
        raise unknown_choice("shader encoding", encoding, ["linear", "log8"])
    if lang not in SIGNATURES:
        raise unknown_choice("shader language", lang, SHADER_LANGS)
    plan, sig = factor_plan(brdf), SIGNATURES[lang]
    out = []
    for k, term in enumerate(plan["terms"]):
        out += [sig["view_k"].format(k=k) + " {"] + _term_body(lang, encoding, params, term, "view", k) + ["}", ""]
        out += [sig["light_k"].format(k=k) + " {"] + projection_lines(lang, term["projections"])
        out += _term_body(lang, encoding, params, term, "light", k) + ["}", ""]
    K = len(plan["terms"])
    out += ["struct BrdfView {"] + [sig["member"].format(k=k) for k in range(K)] + ["};", ""]
    views = ", ".join(f"brdf_view_{k}(v)" for k in range(K))
    out += [sig["view"] + " {", f"    return BrdfView({views});", "}", ""]
    total = " + ".join(f"fv.t{k} * brdf_light_{k}(l, v)" for k in range(K))
    if plan["kd"]:
        total = f"{params.kd()} + {total}"
    out += [sig["light"] + " {", f"    return {total};", "}"]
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
    if hasattr(material, "wgsl") and not isinstance(material, FactoredBRDF):  # e.g. ibl.ggx.GGXMaterial
        return material.wgsl()
    return factored_bindings_wgsl(material) + "\n" + factored_functions(material, encoding=encoding)


def material_maps(material) -> list:
    """The hemisphere maps a renderer material's shader reads (none for Lambert/tabulated)."""
    if not isinstance(material, FactoredBRDF):
        return []
    return list(material.maps)


def scene_wgsl(material, encoding: str = "linear", env=None) -> str:
    """The whole shader module (vertex, shading, G-buffer) for *material*; *env* ``None``
    (no environment: ``env_radiance`` returns 0) or ``(kind, taps, diffuse)`` of
    :func:`brdfactor.render.ibl.shading.env_wgsl` (the environment term, bind group 2)."""
    brdf = shader_header("wgsl", material_maps(material)) + "\n" + material_wgsl(material, encoding)
    envcode = env_wgsl(None) if env is None else env_wgsl(*env)
    return source("scene").replace("{{BRDF}}", brdf).replace("{{ENV}}", envcode)


def material_key(material, encoding: str = "linear") -> tuple:
    """Materials with equal keys share a shader (and pipeline)."""
    if isinstance(material, LambertMaterial):
        return ("lambert",)
    if isinstance(material, TabulatedMaterial):
        return ("tabulated",)
    if hasattr(material, "shader_key") and not isinstance(material, FactoredBRDF):
        return tuple(material.shader_key)
    return ("factored", encoding, material.layout.factors, material.layout.terms, material.has_kd,
            tuple((m.map_name, m.shrink) for m in material.maps))


#: the comment on log8 textures at the top of an exported shader
LOG8_COMMENT = ("// Textures: log8 — 8-bit codes u of log(texel), upload as rgba8unorm (NOT sRGB);\n"
                "// the lookup decodes exp(lo + span * u) after filtering (constants below).\n")


def model_comment(brdf) -> str:
    """The one-line formula of *brdf* for the head of an exported shader."""
    if brdf.layout.n_terms == 1 and not brdf.has_kd:
        return "// f(l, v) = alpha * prod_j T_j(map_j(projection_j(l, v))), McCool, Ang & Ahmad 2001.\n"
    return ("// f(l, v) = " + ("kd + " if brdf.has_kd else "")
            + "sum_k alpha_k * prod_{j in term k} T_j(map_j(projection_j(l, v))): homomorphic factorization\n"
            "// (McCool, Ang & Ahmad 2001) with an additive diffuse term / a sum of products (brdfactor).\n")


def standalone_wgsl(brdf, *, group: int = 0, encoding: str = "linear", texture_format: str = "log8") -> str:
    """A drop-in WGSL file: bindings, helpers, and ``brdf_factored(l, v) -> vec3<f32>``
    with α and kd (and, for ``encoding="log8"``, the decode constants of *texture_format*)
    baked in as constants (written by :func:`brdfactor.render.export.export_wgsl`)."""
    head = (f"// Factored BRDF {brdf.name!r}: layout {brdf.layout.name}, maps "
            f"{', '.join(m.spec() for m in brdf.maps)}\n"
            + model_comment(brdf) +
            "// l toward the light, v toward the viewer, unit, in the local frame\n"
            "// (x tangent, y bitangent = cross(normal, tangent), z normal). No cosine factor.\n"
            "// Sampler: linear min/mag filtering, clamp-to-edge; textures without mipmaps.\n"
            + (LOG8_COMMENT if encoding == "log8" else "") + "\n")
    body = factored_functions(brdf, encoding=encoding,
                              params=ConstantParams(brdf, "wgsl", texture_format, encoding))
    main = ("\n// f in 1/sr, RGB; 0 when l or v is below the horizon (l.z <= 0 or v.z <= 0).\n"
            "fn brdf_factored(l: vec3<f32>, v: vec3<f32>) -> vec3<f32> {\n"
            "    if (l.z <= 0.0 || v.z <= 0.0) {\n"
            "        return vec3<f32>(0.0);\n"
            "    }\n"
            "    return brdf_light(l, v, brdf_view(v));\n"
            "}\n")
    return head + factored_bindings_wgsl(brdf, group=group, alpha_uniform=False) + "\n" + \
        shader_header("wgsl", brdf.maps) + "\n" + body + main

