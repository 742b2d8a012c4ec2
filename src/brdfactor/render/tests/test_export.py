"""Shader export: the WGSL compiles in wgpu and evaluates the model; the GLSL passes
glslangValidator; textures and README are written; the CLI refuses non-factored input.
Parametrised over every registered layout (LAYOUTS) and map (MAPS)."""
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from brdfactor.directions import sample_pairs
from brdfactor.factor import LAYOUTS, MAPS, FactoredBRDF
from brdfactor.factor.texture import quantize_unorm8
from brdfactor.testing import TOL

from .scenes import gpu_or_skip, map_texture
from .test_gpu_shader import product_bound

GLSLANG = shutil.which("glslangValidator") or "/usr/bin/glslangValidator"


#: the layouts the export tests run: every registered one, and a sum of two products
#: (planted with an additive kd, :func:`material`)
EXPORT_LAYOUTS = [*LAYOUTS.choices, "pqpd+hd"]


def material(layout="pqpd", maps=None, interpolation="linear"):
    """A planted model; *maps* one map for every texture, or one per texture (default:
    the registered maps in turn). A sum layout gets α per term and a kd."""
    from brdfactor.factor import get_layout

    lay = get_layout(layout)
    n = lay.n_textures
    if maps is None:
        maps = [MAPS.choices[k % len(MAPS)] for k in range(n)]
    alpha = [[2.5, 1.5, 0.75], [0.5, 0.9, 1.25], [1.0, 1.0, 1.0]][:lay.n_terms] if lay.n_terms > 1 else [2.5, 1.5, 0.75]
    kd = [0.05, 0.1, 0.02] if lay.n_terms > 1 else None
    return FactoredBRDF([map_texture(m, 12 + 4 * k, 20 + k) for k, m in enumerate(maps if isinstance(maps, list) else [maps] * n)], alpha,
                        layout, maps, name="planted", interpolation=interpolation, kd=kd)


def test_wgsl_export_writes_log8_codes_and_their_parameters(tmp_path):
    import json

    from brdfactor.render.export import export_wgsl

    fac = material(interpolation="log")
    files = export_wgsl(fac, tmp_path)  # a log model exports log8
    params = json.loads((tmp_path / "log8_params.json").read_text())["textures"]
    for k, (codes, lo, span) in enumerate(fac.log8()):
        name = f"tex{k}_{fac.layout.texture_names[k]}"
        assert f"{name}.png" in files and not (tmp_path / f"{name}.npy").exists()
        np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / f"{name}.png")), codes)
        np.testing.assert_allclose(params[name]["lo"], lo)
        # decoding the codes gives the texels to within half a code step (relative)
        dec = np.exp(np.asarray(params[name]["lo"]) + np.asarray(params[name]["span"]) * codes / 255.0)
        assert np.all(np.abs(np.log(dec / fac.textures[k])) <= span / 510 + 1e-12)
    assert "log8" in (tmp_path / "README.md").read_text()
    assert "exp2(g)" in (tmp_path / "brdf_factored.wgsl").read_text()


def test_wgsl_export_writes_files_and_textures(tmp_path):
    from brdfactor.render.export import export_wgsl

    fac = material()
    files = export_wgsl(fac, tmp_path, encoding="linear")
    for f in files:
        assert (tmp_path / f).is_file()
    readme = (tmp_path / "README.md").read_text()
    for word in ("@binding(0)", "clamp-to-edge", "tangent", "bitangent", "brdf_factored", "tex2_r"):
        assert word in readme
    for k, tex in enumerate(fac.textures):
        name = f"tex{k}_{fac.layout.texture_names[k]}"
        png = np.asarray(Image.open(tmp_path / f"{name}.png"))
        np.testing.assert_array_equal(png / 255.0, quantize_unorm8(tex))
        np.testing.assert_array_equal(np.load(tmp_path / f"{name}.npy"), tex.astype(np.float32))
    code = (tmp_path / "brdf_factored.wgsl").read_text()
    assert "fn brdf_factored(l: vec3<f32>, v: vec3<f32>) -> vec3<f32>" in code
    assert "2.5" in code  # alpha baked in


@pytest.mark.gpu
@pytest.mark.parametrize("layout", EXPORT_LAYOUTS)
@pytest.mark.parametrize("map_name", MAPS.choices)
def test_exported_wgsl_compiles_and_is_the_model(tmp_path, layout, map_name):
    gpu_or_skip()
    from brdfactor.render.gpu import get_device
    from brdfactor.render.evaluate import gpu_eval
    from brdfactor.render.export import export_wgsl

    fac = material(layout, map_name, interpolation="log")
    export_wgsl(fac, tmp_path)  # a log model exports log8 by default
    code = (tmp_path / "brdf_factored.wgsl").read_text()
    assert "exp2(g)" in code
    dev = get_device()
    # a render pipeline using the function, as an engine would
    module = dev.create_shader_module(code=code + """
@vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(f32(i & 1u), f32(i >> 1u), 0.0, 1.0);
}
@fragment fn fs(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let l = normalize(vec3<f32>(p.x * 0.001, 0.2, 1.0));
    return vec4<f32>(brdf_factored(l, vec3<f32>(0.0, 0.0, 1.0)), 1.0);
}
""")
    dev.create_render_pipeline(layout="auto", vertex={"module": module, "entry_point": "vs"},
                               fragment={"module": module, "entry_point": "fs",
                                         "targets": [{"format": "rgba16float"}]})
    # and evaluated in a compute shader: the model, to the lookup tolerance
    wi, wo = sample_pairs(2000, seed=9)
    f = gpu_eval(fac, wi, wo, texture_format="log8", code=code)
    err = np.abs(f - fac.eval(wi, wo, quantize="log8"))
    assert np.all(err <= product_bound(fac, wi, wo, "log8", TOL["gpu_lookup_log8"]))


def _validate(path, *extra):
    return subprocess.run([GLSLANG, *extra, str(path)], capture_output=True, text=True)


@pytest.mark.skipif(not shutil.which("glslangValidator") and not __import__("os").path.exists(GLSLANG),
                    reason="glslangValidator is not installed")
@pytest.mark.parametrize("layout", EXPORT_LAYOUTS)
@pytest.mark.parametrize("map_name", MAPS.choices)
@pytest.mark.parametrize("interpolation", ["log", "linear"])
def test_glsl_export_passes_glslang(tmp_path, layout, map_name, interpolation):
    from brdfactor.render.glsl import export_glsl

    fac = material(layout, map_name, interpolation=interpolation)
    files = export_glsl(fac, tmp_path)
    assert "brdf_factored.glsl" in files and "example.frag" in files
    frag = tmp_path / "example.frag"
    for flags in ((), ("-V", "-o", str(tmp_path / "x.spv"))):  # OpenGL GLSL and Vulkan GLSL
        r = _validate(frag, *flags)
        assert r.returncode == 0, r.stdout + r.stderr
    # the validator does reject a broken shader (the check can fail)
    bad = tmp_path / "bad.frag"
    bad.write_text(frag.read_text().replace("brdf_light(l, v, brdf_view(v))", "brdf_lite(l, v, brdf_view(v))"))
    assert _validate(bad).returncode != 0
    code = (tmp_path / "brdf_factored.glsl").read_text()
    assert "#version" not in code and "vec3 brdf_factored(vec3 l, vec3 v)" in code
    assert code.count("uniform sampler2D") == fac.layout.n_textures


GLSL_EVAL_MAIN = """
layout(std430, set = 1, binding = 0) readonly buffer Dirs { vec4 dirs[]; };
layout(std430, set = 1, binding = 1) buffer Out { vec4 outv[]; };
void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(outv.length())) return;
    outv[i] = vec4(brdf_factored(dirs[2 * i].xyz, dirs[2 * i + 1].xyz), 0.0);
}
"""


@pytest.mark.gpu
@pytest.mark.skipif(not __import__("os").path.exists(GLSLANG), reason="glslangValidator is not installed")
@pytest.mark.parametrize("layout", EXPORT_LAYOUTS)
@pytest.mark.parametrize("map_name", MAPS.choices)
@pytest.mark.parametrize("fmt", ["log8", "float16"])
def test_exported_glsl_evaluates_the_model(tmp_path, layout, map_name, fmt):
    """Compile the exported GLSL (as Vulkan GLSL, combined samplers split into
    texture + sampler, which WebGPU needs) to SPIR-V and run it in wgpu."""
    import re

    gpu_or_skip()
    from brdfactor.render.glsl import standalone_glsl
    from brdfactor.render.evaluate import gpu_eval

    fac = material(layout, map_name, interpolation="log" if fmt == "log8" else "linear")
    lib = re.sub(r"layout\(binding = (\d+)\) uniform sampler2D (brdf_tex\d+);",
                 lambda m: f"layout(set = 0, binding = {int(m.group(1)) + 1}) uniform texture2D {m.group(2)}_t;\n"
                           f"#define {m.group(2)} sampler2D({m.group(2)}_t, brdf_smp)",
                 standalone_glsl(fac, "log8" if fmt == "log8" else "linear"))
    assert lib.count("#define brdf_tex") == fac.layout.n_textures
    src = tmp_path / "eval.comp"
    src.write_text("#version 450\nlayout(local_size_x = 64) in;\n"
                   "layout(set = 0, binding = 0) uniform sampler brdf_smp;\n" + lib + GLSL_EVAL_MAIN)
    r = _validate(src, "-V", "-o", str(tmp_path / "eval.spv"))
    assert r.returncode == 0, r.stdout + r.stderr
    wi, wo = sample_pairs(2000, seed=10)
    f = gpu_eval(fac, wi, wo, texture_format=fmt, spirv=(tmp_path / "eval.spv").read_bytes())
    q = "log8" if fmt == "log8" else 16
    err = np.abs(f - fac.eval(wi, wo, quantize=q))
    assert np.all(err <= product_bound(fac, wi, wo, q, TOL[f"gpu_lookup_{fmt}"]))


def test_export_encoding_follows_the_model_and_refuses_the_other(tmp_path):
    from brdfactor.errors import InputError
    from brdfactor.render.export import export_encoding, export_wgsl

    log, lin = material("pqp", interpolation="log"), material("pqp")
    assert export_encoding(log) == "log8" and export_encoding(lin) == "linear"
    for model, wrong in ((log, "linear"), (lin, "log8")):
        with pytest.raises(InputError, match="different model"):
            export_wgsl(model, tmp_path / wrong, encoding=wrong)
        assert not (tmp_path / wrong).exists()
    with pytest.raises(InputError, match="PNG"):
        export_encoding(log, None, formats=("npy",))


def test_export_cli(tmp_path, capsys):
    from brdfactor.cli.main import main
    from brdfactor.factor import io

    fac = material("pqp")
    path = io.save(fac, tmp_path / "planted.bfac")
    rc = main(["export", str(path), "--wgsl", str(tmp_path / "w"), "--glsl", str(tmp_path / "g"),
               "--encoding", "linear", "--textures", "png"])
    assert rc == 0
    assert (tmp_path / "w" / "brdf_factored.wgsl").is_file() and (tmp_path / "g" / "example.frag").is_file()
    assert (tmp_path / "w" / "tex1_q.png").is_file() and not (tmp_path / "w" / "tex1_q.npy").exists()
    assert main(["export", "lambert:albedo=0.5", "--wgsl", str(tmp_path / "x")]) == 2
    assert "not a factored BRDF" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    assert main(["export", str(path)]) == 2
