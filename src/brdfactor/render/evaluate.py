"""Evaluate a factored BRDF's generated WGSL (or compiled SPIR-V) function on the GPU.

The shader-level twin of ``FactoredBRDF.eval(wi, wo, quantize=texture_format)``: the exported
``brdf_factored(l, v)`` runs in a compute shader over arbitrary direction pairs, with
the textures uploaded exactly as the renderer uploads them
(:func:`brdfactor.render.renderer.upload_texture_2d`). Used by the tests that prove
the generated shader is the model, and handy to check an exported shader.
"""
from __future__ import annotations

import numpy as np

from .._optional import require
from ..base.source import check_directions
from .gpu import get_device, run_pair_kernel
from .renderer import upload_texture_2d
from .shaders import shader_encoding, standalone_wgsl

_EVAL_MAIN = """
@group(1) @binding(0) var<storage, read> brdf_eval_dirs: array<vec4<f32>>;
@group(1) @binding(1) var<storage, read_write> brdf_eval_out: array<vec4<f32>>;

@compute @workgroup_size(64)
fn brdf_eval_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&brdf_eval_out)) {
        return;
    }
    let l = brdf_eval_dirs[2u * i].xyz;
    let v = brdf_eval_dirs[2u * i + 1u].xyz;
    brdf_eval_out[i] = vec4<f32>(brdf_factored(l, v), 0.0);
}
"""


def gpu_eval(brdf, wi, wo, *, texture_format: str | None = None, code: str | None = None,
             spirv: bytes | None = None, device=None) -> np.ndarray:
    """Evaluate a factored BRDF with its exported WGSL function on the GPU.

    Runs ``brdf_factored(l, v)`` of :func:`~brdfactor.render.shaders.standalone_wgsl`
    (or the given WGSL ``code`` defining it with the same bindings) in a compute
    shader, with the textures uploaded as the renderer does. The CPU twin is
    ``brdf.eval(wi, wo, quantize=texture_format)`` (``"log8"``, ``"unorm8"``, ``"float16"``). ``spirv`` instead gives a whole compiled
    compute shader (entry point ``main``) with the same interface: the sampler at
    group 0 binding 0, texture *k* at binding 1 + k, the direction pairs (``vec4``
    l, v interleaved) at group 1 binding 0 and the ``vec4`` results at binding 1.

    Parameters
    ----------
    wi, wo : (N, 3) arrays
        Unit directions in the local frame.

    Returns
    -------
    f : (N, 3) float64 (computed in float32)
    """
    require("wgpu", "GPU evaluation")  # a clear message when the render extra is missing
    texture_format = brdf.check_format(texture_format or brdf.storage_8bit)
    wi, wo = check_directions(wi, wo)
    d = device or get_device()
    if spirv is not None:
        module, entry = d.create_shader_module(code=bytes(spirv)), "main"
    else:
        module, entry = d.create_shader_module(code=(code or standalone_wgsl(
            brdf, encoding=shader_encoding(brdf, texture_format), texture_format=texture_format))
                                               + _EVAL_MAIN), "brdf_eval_main"
    pipe = d.create_compute_pipeline(layout="auto", compute={"module": module, "entry_point": entry})
    sampler = d.create_sampler(mag_filter="linear", min_filter="linear", mipmap_filter="nearest",
                               address_mode_u="clamp-to-edge", address_mode_v="clamp-to-edge")
    textures = [upload_texture_2d(d, t, texture_format, brdf.interpolation) for t in brdf.textures]
    g0 = d.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=[
        {"binding": 0, "resource": sampler}] + [
        {"binding": 1 + k, "resource": t.create_view()} for k, t in enumerate(textures)])
    return run_pair_kernel(d, pipe, wi, wo, io_group=1, groups={0: g0})[:, 0, :3]
