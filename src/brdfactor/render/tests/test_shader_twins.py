"""The shader twins of every registered hemisphere map and of every projection.

Each map class of :data:`brdfactor.factor.maps.MAPS` carries ``brdf_map_<name>(w, shrink)``
in WGSL and GLSL (``HemisphereMap.shader_twin``), and the generated shaders compute the
projections of :data:`brdfactor.factor.layout.PROJECTIONS` with
:func:`brdfactor.render.shaders.projection_lines`. Everything here is parametrised over
the registries, so a new map module is checked the moment it exists:

* on the CPU (no GPU adapter needed): both twins exist with the right signature, and the
  GLSL compiles to SPIR-V with glslangValidator (there is no CPU-only WGSL compiler in
  the environment: the WGSL is compiled by wgpu in the GPU tests);
* on the GPU (``gpu`` marker; lavapipe counts): a compute shader built from the WGSL
  (compiled by wgpu) and one built from the GLSL (compiled to SPIR-V, run by wgpu)
  evaluate the maps and projections at random directions, to TOL["shader_map_twin"] /
  TOL["shader_projection_twin"] of ``get_map(name).forward`` / ``project(name, wi, wo)``;
  and the renderer draws a material of each map (layout ``pqpd``: every projection).

The exported shaders are checked over the registries in test_export.py and the
generated BRDF function over every layout and map in test_gpu_shader.py.
"""
import os
import shutil
import subprocess

import numpy as np
import pytest

from brdfactor._optional import require
from brdfactor.directions import sample_pairs
from brdfactor.factor import FactoredBRDF, project
from brdfactor.factor.layout import PROJECTIONS
from brdfactor.factor.maps import MAPS, HemisphereMap, get_map
from brdfactor.factor.maps.base import SHADER_SIGNATURES, MissingShaderTwinError
from brdfactor.render import glsl, shaders
from brdfactor.render.gpu import run_pair_kernel
from brdfactor.render.renderer import Renderer
from brdfactor.render.shaders import PROJECTION_EXPR, SHADER_LANGS, projection_lines, shader_header
from brdfactor.testing import TOL

from .scenes import camera, cpu_shade, gpu_or_skip, psnr, map_texture, smooth_texture, some_lights, uv_sphere

GLSLANG = shutil.which("glslangValidator") or "/usr/bin/glslangValidator"
needs_glslang = pytest.mark.skipif(not os.path.exists(GLSLANG), reason="glslangValidator is not installed")
#: a shrink every map accepts, unlike the defaults (7/8 and 1)
OTHER_SHRINK = 0.75


def _vec4(lang: str, expr: str, n: int) -> str:
    pad = ", 0.0" * (4 - n)
    return f"vec4<f32>({expr}{pad})" if lang == "wgsl" else f"vec4({expr}{pad})"


def kernel(lang: str, maps, exprs) -> str:
    """A compute shader: the header of *maps*, then for each pair i (l, v interleaved
    ``vec4`` at binding 0) the ``vec4`` of each ``(expression, components)`` of *exprs*
    at ``out[K i + k]`` (binding 1). The locals h and d are defined (projection_lines)."""
    lets = "\n".join(projection_lines(lang, PROJECTIONS))
    k = len(exprs)
    stores = "\n".join(f"    twin_out[{k}u * i + {j}u] = {_vec4(lang, e, n)};" for j, (e, n) in enumerate(exprs))
    if lang == "wgsl":
        return shader_header("wgsl", maps) + f"""
@group(0) @binding(0) var<storage, read> twin_in: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> twin_out: array<vec4<f32>>;

@compute @workgroup_size(64)
fn twin_main(@builtin(global_invocation_id) id: vec3<u32>) {{
    let i = id.x;
    if (i >= arrayLength(&twin_in) / 2u) {{
        return;
    }}
    let l = twin_in[2u * i].xyz;
    let v = twin_in[2u * i + 1u].xyz;
{lets}
{stores}
}}
"""
    return f"""#version 450
layout(local_size_x = 64) in;
layout(std430, set = 0, binding = 0) readonly buffer TwinIn {{ vec4 twin_in[]; }};
layout(std430, set = 0, binding = 1) buffer TwinOut {{ vec4 twin_out[]; }};

{shader_header("glsl", maps)}
void main() {{
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(twin_in.length()) / 2u) {{
        return;
    }}
    vec3 l = twin_in[2u * i].xyz;
    vec3 v = twin_in[2u * i + 1u].xyz;
{lets}
{stores}
}}
"""


def compile_glsl(code: str, tmp_path) -> bytes:
    """SPIR-V of a GLSL compute shader (glslangValidator -V); fails the test on errors."""
    src, spv = tmp_path / "twin.comp", tmp_path / "twin.spv"
    src.write_text(code)
    r = subprocess.run([GLSLANG, "-V", "-o", str(spv), str(src)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr + "\n" + code
    return spv.read_bytes()


def map_exprs(name: str) -> list:
    return [(f"brdf_map_{name}(l, {shaders.wgsl_float(s)})", 2)
            for s in (MAPS[name].default_shrink, OTHER_SHRINK)]


def run_kernel(lang: str, maps, exprs, wi, wo, tmp_path) -> np.ndarray:
    """Evaluate *exprs* (see :func:`kernel`) at the pairs (wi, wo): ``(N, K, 4)``."""
    d = gpu_or_skip()
    require("wgpu", "the shader twin tests")
    code = kernel(lang, maps, exprs)
    if lang == "wgsl":
        module, entry = d.create_shader_module(code=code), "twin_main"
    else:
        module, entry = d.create_shader_module(code=compile_glsl(code, tmp_path)), "main"
    pipe = d.create_compute_pipeline(layout="auto", compute={"module": module, "entry_point": entry})
    return run_pair_kernel(d, pipe, wi, wo, outputs=len(exprs))


def twin_pairs(n: int = 400, seed: int = 21):
    """Random pairs plus the singular and grazing ones (poles, horizon, wedge edges,
    l = v, l ≈ -v reflected), as float32 values (what the GPU reads)."""
    wi, wo = sample_pairs(n, seed=seed)
    s = np.sqrt(0.5)
    special_i = [[0, 0, 1], [0, 0, 1], [1e-4, 0, 1], [1, 0, 0], [0, -1, 0], [s, s, 0], [-s, s, 0],
                 [0.6, 0.6, 0.52915026], [0.999, 0, 0.0447], [0.3, -0.4, 0.8660254]]
    special_o = [[0, 0, 1], [0.6, 0, 0.8], [0, 0, 1], [0, 0, 1], [0, 1e-4, 1], [0.6, 0, 0.8], [0, 0, 1],
                 [-0.6, -0.6, 0.52915026], [-0.999, 0, 0.0447], [0.3, -0.4, 0.8660254]]
    wi = np.concatenate([np.asarray(special_i, float), wi])
    wo = np.concatenate([np.asarray(special_o, float), wo])
    wi /= np.linalg.norm(wi, axis=1, keepdims=True)
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    return wi.astype(np.float32).astype(np.float64), wo.astype(np.float32).astype(np.float64)


# ---------------------------------------------------------------- CPU only


@pytest.mark.parametrize("lang", SHADER_LANGS)
@pytest.mark.parametrize("map_name", MAPS.choices)
def test_every_map_has_both_twins(map_name, lang):
    text = MAPS[map_name].shader_twin(lang)
    assert SHADER_SIGNATURES[lang].format(name=map_name) in text
    assert text.count("{") == text.count("}") > 0
    header = shader_header(lang, [map_name])
    assert shaders.source("brdf_common", lang) in header and text in header


def test_every_projection_has_a_shader_expression():
    assert set(PROJECTION_EXPR) == set(PROJECTIONS)
    for p in PROJECTIONS:
        projection_lines("wgsl", [p])  # defined, with what it reads
    assert projection_lines("glsl", ["d"]) == ["    vec3 h = normalize(l + v);",
                                               "    vec3 d = brdf_difference_vector(l, h);"]


@needs_glslang
@pytest.mark.parametrize("map_name", MAPS.choices)
def test_glsl_map_twin_compiles(tmp_path, map_name):
    compile_glsl(kernel("glsl", [map_name], map_exprs(map_name)), tmp_path)


@needs_glslang
@pytest.mark.parametrize("proj", PROJECTIONS)
def test_glsl_projection_compiles(tmp_path, proj):
    compile_glsl(kernel("glsl", [], [(PROJECTION_EXPR[proj], 3)]), tmp_path)


@needs_glslang
def test_glsl_compile_check_can_fail(tmp_path):
    with pytest.raises(AssertionError, match="brdf_map_nowhere"):
        compile_glsl(kernel("glsl", [], [("brdf_map_nowhere(l, 1.0)", 2)]), tmp_path)


class NoTwinMap(HemisphereMap):
    """A Python-only map (not registered): the parabolic map without shader twins."""

    map_name = "notwin"

    def _to_square(self, w):
        return w[:, :2] / (1.0 + w[:, 2:3])

    def _from_square(self, ab):
        return get_map("parabolic:shrink=1")._from_square(ab)

    def _square_jacobian(self, ab):
        return get_map("parabolic:shrink=1")._square_jacobian(ab)


class MisnamedTwinMap(NoTwinMap):
    map_name = "misnamed"
    wgsl = MAPS["parabolic"].wgsl
    glsl = MAPS["parabolic"].glsl


def test_missing_twin_is_a_clear_error():
    fac = FactoredBRDF([smooth_texture(8, 1), smooth_texture(8, 2)], 1.0, "pqp", NoTwinMap())
    with pytest.raises(MissingShaderTwinError, match=r"'notwin'.*no WGSL twin.*`wgsl`"):
        shaders.standalone_wgsl(fac)
    with pytest.raises(MissingShaderTwinError, match=r"'notwin'.*no GLSL twin.*`glsl`"):
        glsl.standalone_glsl(fac)
    with pytest.raises(MissingShaderTwinError, match="does not define `fn brdf_map_misnamed"):
        MisnamedTwinMap.shader_twin("wgsl")
    # the Python side does not need the twins
    assert np.all(np.isfinite(fac.eval(*sample_pairs(10, seed=1))))


# ---------------------------------------------------------------- on the GPU


@pytest.mark.gpu
@pytest.mark.parametrize("lang", SHADER_LANGS)
@pytest.mark.parametrize("map_name", MAPS.choices)
def test_map_twin_is_the_python_map(tmp_path, map_name, lang):
    if lang == "glsl" and not os.path.exists(GLSLANG):
        pytest.skip("glslangValidator is not installed")
    wi, wo = twin_pairs()
    got = run_kernel(lang, [map_name], map_exprs(map_name), wi, wo, tmp_path)
    for k, shrink in enumerate((MAPS[map_name].default_shrink, OTHER_SHRINK)):
        want = get_map(f"{map_name}:shrink={shrink!r}").forward(wi)
        err = np.abs(got[:, k, :2] - want).max(axis=1)
        assert err.max() <= TOL["shader_map_twin"], \
            f"{lang} {map_name} shrink {shrink}: error {err.max():.3g} at w = {wi[np.argmax(err)]}"


@pytest.mark.gpu
@pytest.mark.parametrize("lang", SHADER_LANGS)
@pytest.mark.parametrize("proj", PROJECTIONS)
def test_projection_twin_is_the_python_projection(tmp_path, proj, lang):
    if lang == "glsl" and not os.path.exists(GLSLANG):
        pytest.skip("glslangValidator is not installed")
    wi, wo = twin_pairs()
    got = run_kernel(lang, [], [(PROJECTION_EXPR[proj], 3)], wi, wo, tmp_path)[:, 0, :3]
    err = np.abs(got - project(proj, wi, wo)).max(axis=1)
    assert err.max() <= TOL["shader_projection_twin"], \
        f"{lang} {proj}: error {err.max():.3g} at pair {np.argmax(err)}"


@pytest.mark.gpu
@pytest.mark.parametrize("map_name", MAPS.choices)
def test_renderer_draws_every_map(map_name):
    """The renderer's scene shader (shaders.scene_wgsl) with each map, against the CPU
    shading of its G-buffer (as test_gpu_render does for the built-in maps)."""
    gpu_or_skip()
    renderer, mesh, cam, lights = Renderer(), uv_sphere(), camera(96), some_lights(3)
    fac = FactoredBRDF([map_texture(map_name, 12 + 8 * k, k) for k in range(3)], [3.0, 2.0, 1.5], "pqpd", map_name)
    res = renderer.render(mesh, fac, cam, lights, texture_format="float16")
    gb = renderer.gbuffer(mesh, cam)
    cpu, _ = cpu_shade(gb, lambda l, v: fac.eval(l, v, quantize=16), cam, lights)
    assert res.image[gb.mask].std() > 5  # a textured, non-flat image
    assert psnr(res.image / 255.0, cpu, gb.mask) >= TOL["gpu_cpu_psnr"]
