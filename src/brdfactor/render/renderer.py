r"""Offscreen real-time renderer (wgpu / WebGPU) of factored, tabulated and Lambertian BRDFs.

One forward pass shades every pixel of a triangle mesh (depth tested) with

.. math:: L = \sum_k I_k\, f(l_k, v)\, \max(n\cdot l_k, 0), \qquad
          \text{display} = \mathrm{srgb}(\mathrm{tonemap}(\text{exposure}\cdot L))

(:mod:`brdfactor.render.scene`), writing the linear HDR radiance (``rgba16float`` or
``rgba32float``) and the display colour (``rgba8unorm``, encoded in the shader with
the same function as :func:`~brdfactor.render.scene.tonemap`) as two targets. A
second pipeline with the *same* vertex stage writes the G-buffer (world position,
normal, tangent as ``rgba32float``) that the CPU reference shades: both passes see
the same interpolated attributes and build the same frame from them (see
:class:`~brdfactor.render.scene.GBuffer`).

The shader of a :class:`~brdfactor.factor.FactoredBRDF` is generated for its layout
and maps (:mod:`brdfactor.render.shaders`); textures are uploaded as ``rgba8unorm``
(``texture_format="unorm8"``), as 8-bit codes of their logarithm (``"log8"``: the
shader decodes ``exp(lo + span·u)`` after filtering,
:func:`~brdfactor.factor.texture.encode_log8`) or ``rgba16float`` (``"float16"``) —
by default each model's own ``FactoredBRDF.storage_8bit`` — and
sampled with a linear, clamp-to-edge sampler, so ``FactoredBRDF.eval(...,
quantize=texture_format)`` is the CPU twin of the GPU lookup. How close the twin is depends on the GPU's filtering
precision: real GPUs weight the 4 taps with 8 fractional bits (error < 1/512 of the
texel difference); Mesa's lavapipe filters ``rgba8unorm`` in 8-bit fixed point, so each
lookup's *result* is rounded to 1/255 (``rgba16float`` is filtered in float32 there,
exact to ~1e-6). Both stay far inside ``TOL["gpu_cpu_psnr"]`` on the final image.

McCool, Ang & Ahmad, "Homomorphic Factorization of BRDFs for High-Performance
Rendering", SIGGRAPH 2001.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .._optional import require
from ..errors import InputError, unknown_choice
from ..factor.model import FactoredBRDF
from ..factor.texture import LOG8_FLOOR, encode_log8
from .gpu import get_device
from .ibl.envgpu import EnvBinder
from .ibl.tables import METHODS as ENV_METHODS
from .ibl.ggx import GGXMaterial
from .ibl.prefilter import DEFAULT_HEIGHT
from .ibl.realtime import EnvLighting, check_rows, prepare_environment
from .materials import LambertMaterial, TabulatedMaterial
from .scene import Camera, GBuffer, Light
from .shaders import (ALPHA_BINDING, MATERIAL_UNIFORM_BYTES, UNIFORM_ROWS, log8_constants, material_key, scene_wgsl,
                      shader_encoding)

#: renderer texture formats of factor textures -> the WebGPU format they upload as
TEXTURE_FORMATS = {"log8": "rgba8unorm", "unorm8": "rgba8unorm", "float16": "rgba16float"}
#: None: each factored material in its own 8-bit storage (FactoredBRDF.storage_8bit:
#: log8 for "log" interpolation, unorm8 for "linear")
DEFAULT_TEXTURE_FORMAT = None
HDR_FORMATS = ("rgba16float", "rgba32float")
OPERATORS = {"reinhard": 0, "clamp": 1}
GBUFFER_FORMAT = "rgba32float"
DEPTH_FORMAT = "depth32float"
DISPLAY_FORMAT = "rgba8unorm"
#: shading pipelines are specialised to light counts up to this (one pipeline per count,
#: built on first use); more lights use one pipeline that reads the count from the frame
SPECIALISED_LIGHTS = 8


@dataclass
class RenderResult:
    """A rendered frame.

    Attributes
    ----------
    image : (H, W, 3) uint8
        Display colour, sRGB encoded (exposure, tone map and sRGB applied in the shader).
    hdr : (H, W, 3) float32
        Linear radiance before exposure.
    mask : (H, W) bool
        True where the mesh covers the pixel.
    """

    image: np.ndarray
    hdr: np.ndarray
    mask: np.ndarray


def _as_light_list(lights) -> list:
    if isinstance(lights, Light):
        return [lights]
    lights = list(lights)
    for k, li in enumerate(lights):
        if not isinstance(li, Light):
            raise InputError(f"light {k} is a {type(li).__name__}, expected render.scene.Light")
        if li.kind not in ("point", "directional"):
            raise unknown_choice("light kind", li.kind, ["point", "directional"])
    return lights


def _check_mesh(mesh):
    v = np.asarray(mesh.positions)
    for name in ("positions", "normals", "tangents"):
        a = np.asarray(getattr(mesh, name))
        if a.shape != v.shape or a.ndim != 2 or a.shape[1] != 3:
            raise InputError(f"mesh {mesh.name!r}: {name} must have shape (V, 3) like positions, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"mesh {mesh.name!r}: {name} has non-finite values")
    f = np.asarray(mesh.faces)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] == 0:
        raise InputError(f"mesh {mesh.name!r}: faces must have shape (F, 3), F > 0, got {f.shape}")
    if f.min() < 0 or f.max() >= v.shape[0]:
        raise InputError(f"mesh {mesh.name!r}: face indices outside 0..{v.shape[0] - 1}")


def upload_texture_2d(device, data: np.ndarray, texture_format: str = "unorm8", interpolation: str = "linear"):
    """Upload an ``(H, W, 3)`` texture as ``rgba8unorm`` (``unorm8``: ``round(255·clip(x, 0, 1))``,
    = :func:`~brdfactor.factor.texture.quantize_unorm8`; ``log8``: the codes of
    :func:`~brdfactor.factor.texture.encode_log8`) or ``rgba16float``
    (= :func:`~brdfactor.factor.texture.quantize_float16`; of log T for a ``"log"`` model's
    texture, *interpolation*); row 0 is t = 0."""
    import wgpu

    if texture_format not in TEXTURE_FORMATS:
        raise unknown_choice("texture format", texture_format, TEXTURE_FORMATS)
    h, w, _ = data.shape
    if interpolation == "log" and texture_format == "float16":
        data = np.log(np.maximum(data, LOG8_FLOOR))
    rgba = np.concatenate([data, np.ones((h, w, 1))], axis=2)
    if texture_format == "log8":
        arr = np.concatenate([encode_log8(data)[0], np.full((h, w, 1), 255, np.uint8)], axis=2)
    elif texture_format == "unorm8":
        arr = np.round(np.clip(rgba, 0.0, 1.0) * 255.0).astype(np.uint8)
    else:
        arr = rgba.astype(np.float16)
    arr = np.ascontiguousarray(arr)
    U = wgpu.TextureUsage
    tex = device.create_texture(size=(w, h, 1), format=TEXTURE_FORMATS[texture_format],
                                usage=U.TEXTURE_BINDING | U.COPY_DST)
    device.queue.write_texture({"texture": tex, "origin": (0, 0, 0), "mip_level": 0}, arr,
                               {"offset": 0, "bytes_per_row": w * arr.itemsize * 4, "rows_per_image": h},
                               (w, h, 1))
    return tex


def _material_uniform(material, encoding: str, texture_format: str) -> np.ndarray:
    """The material uniform (vec4 rows of float32): ``BrdfMaterial`` of
    :data:`~brdfactor.render.shaders.MATERIAL_STRUCT` for a factored material (α per term,
    log8 biases per term, kd, log8 spans per texture); row 0 = α for Lambert/tabulated."""
    uni = np.zeros((MATERIAL_UNIFORM_BYTES // 16, 4), np.float32)
    if isinstance(material, GGXMaterial):
        rows = material.uniform_rows()
        uni[:len(rows)] = rows
        return uni
    if not isinstance(material, FactoredBRDF):
        uni[0, :3] = material.alpha
        return uni
    rows = UNIFORM_ROWS
    uni[rows["alpha"]:rows["alpha"] + len(material.alphas), :3] = material.alphas
    uni[rows["kd"], :3] = material.kd
    if encoding == "log8":
        c = log8_constants(material, texture_format)
        for k, (vb, lb) in enumerate(zip(c["view_bias"], c["light_bias"])):
            uni[rows["view_bias"] + k, :3], uni[rows["light_bias"] + k, :3] = vb, lb
        for t, span2 in enumerate(c["span2"]):
            uni[rows["log2_span"] + t, :3] = span2
    return uni


class Renderer:
    """Render meshes with BRDF materials into offscreen images.

    Parameters
    ----------
    texture_format : {None, "log8", "unorm8", "float16"}
        How factor textures are stored on the GPU, for every material; None (default):
        each material's ``storage_8bit`` (log8 for "log" interpolation, else unorm8).
    hdr_format : {"rgba16float", "rgba32float"}
        The linear radiance target.
    msaa : {1, 4}
        Samples per pixel of the shading pass (1: the CPU reference matches pixel for
        pixel; the G-buffer pass is never multisampled).
    cull : {"back", "none"}
        Face culling (meshes are counter-clockwise seen from outside).
    device : wgpu.GPUDevice, optional
        Defaults to :func:`brdfactor.render.gpu.get_device`.
    env_taps : {1, 4, "auto"}
        Taps along a factored material's lobe under an environment (:mod:`brdfactor.render.ibl.lobes`;
        default 1, the faster; 4 keeps more of an anisotropic lobe's shape).
    env_diffuse : {"sh", "layer"}
        How a factored material's diffuse part gathers an environment (:mod:`brdfactor.render.ibl.realtime`;
        default nine SH coefficients).
    env_method : {"auto", "lobe", "fis"}
        A factored material's environment table (:mod:`brdfactor.render.ibl.tables`): the lobe
        table, filtered importance sampling with the model's own h densities, or (default) FIS
        only where the lobe is sharper than the lobe table holds.
    env_rows : int
        Rows of the prefiltered environment layers (a power of two, 16 to 1024; default 256,
        0.7° texels): more rows keep sharper reflections, at 4 × the memory per doubling
        (:mod:`brdfactor.render.ibl.prefilter`).

    Materials are a :class:`~brdfactor.factor.FactoredBRDF`, a
    :class:`~brdfactor.render.materials.LambertMaterial` or a
    :class:`~brdfactor.render.materials.TabulatedMaterial` (or, for comparisons, a
    :class:`~brdfactor.render.ibl.ggx.GGXMaterial`); GPU copies of meshes and
    materials are cached while the same objects are passed again. ``env=`` of
    :meth:`render` lights the scene by an environment too (:mod:`brdfactor.render.ibl`):
    factored, Lambertian and GGX materials.
    """

    def __init__(self, *, texture_format: str | None = DEFAULT_TEXTURE_FORMAT, hdr_format: str = "rgba16float",
                 msaa: int = 1, cull: str = "back", device=None, env_taps=1, env_diffuse: str = "sh",
                 env_method: str = "auto", env_rows: int = DEFAULT_HEIGHT):

        self.wgpu = require("wgpu", "GPU rendering")
        if texture_format is not None and texture_format not in TEXTURE_FORMATS:
            raise unknown_choice("texture format", texture_format, TEXTURE_FORMATS)
        if hdr_format not in HDR_FORMATS:
            raise unknown_choice("HDR format", hdr_format, HDR_FORMATS)
        if msaa not in (1, 4):
            raise InputError(f"msaa must be 1 or 4, got {msaa!r}")
        if cull not in ("back", "none"):
            raise unknown_choice("cull mode", cull, ["back", "none"])
        if env_method not in ENV_METHODS:
            raise unknown_choice("environment lighting method", env_method, ENV_METHODS)
        self.texture_format = texture_format
        self.hdr_format = hdr_format
        self.msaa = msaa
        self.cull = cull
        self.device = device or get_device()
        self._targets = None
        self._meshes = {}
        self._materials = {}
        self._pipelines = {}
        self._lights_buf = None
        self._wait_mode = None
        self._env_options = (env_taps, env_diffuse, env_method)
        self.env_rows = check_rows(env_rows)
        self._env_binder = None
        self._lightings = {}
        self._frame_buf = self.device.create_buffer(
            size=112, usage=self.wgpu.BufferUsage.UNIFORM | self.wgpu.BufferUsage.COPY_DST
            | self.wgpu.BufferUsage.COPY_SRC)
        self._group0_layout = self.device.create_bind_group_layout(entries=[
            {"binding": 0, "visibility": self.wgpu.ShaderStage.VERTEX | self.wgpu.ShaderStage.FRAGMENT,
             "buffer": {"type": "uniform"}},
            {"binding": 1, "visibility": self.wgpu.ShaderStage.FRAGMENT,
             "buffer": {"type": "read-only-storage"}},
        ])

    # ------------------------------------------------------------------ targets
    def _ensure_targets(self, width: int, height: int, *, gbuffer: bool = False):
        if self._targets and self._targets["size"] == (width, height):
            t = self._targets
            if gbuffer and "g_position" not in t:
                self._add_gbuffer_targets(t)
            return t
        if width < 1 or height < 1 or width > 8192 or height > 8192:
            raise InputError(f"image size must be within 1..8192, got {width}x{height}")
        U = self.wgpu.TextureUsage
        d = self.device

        def tex(fmt, usage, samples=1):
            return d.create_texture(size=(width, height, 1), format=fmt, usage=usage, sample_count=samples)

        t = {"size": (width, height)}
        t["hdr"] = tex(self.hdr_format, U.RENDER_ATTACHMENT | U.COPY_SRC)
        t["display"] = tex(DISPLAY_FORMAT, U.RENDER_ATTACHMENT | U.COPY_SRC | U.TEXTURE_BINDING)
        t["depth"] = tex(DEPTH_FORMAT, U.RENDER_ATTACHMENT)
        if self.msaa > 1:
            t["hdr_ms"] = tex(self.hdr_format, U.RENDER_ATTACHMENT, self.msaa)
            t["display_ms"] = tex(DISPLAY_FORMAT, U.RENDER_ATTACHMENT, self.msaa)
            t["depth_ms"] = tex(DEPTH_FORMAT, U.RENDER_ATTACHMENT, self.msaa)
        t["views"] = {k: v.create_view() for k, v in t.items() if k not in ("size",)}
        if gbuffer:
            self._add_gbuffer_targets(t)
        self._targets = t
        return t

    def _add_gbuffer_targets(self, t):
        """The three float32 G-buffer targets, allocated on the first G-buffer pass."""
        width, height = t["size"]
        U = self.wgpu.TextureUsage
        for name in ("g_position", "g_normal", "g_tangent"):
            t[name] = self.device.create_texture(size=(width, height, 1), format=GBUFFER_FORMAT,
                                                 usage=U.RENDER_ATTACHMENT | U.COPY_SRC)
            t["views"][name] = t[name].create_view()

    @property
    def display_texture(self):
        """The ``rgba8unorm`` texture the last :meth:`encode` drew the display image into
        (None before the first frame)."""
        return self._targets["display"] if self._targets else None

    def clear_cache(self) -> None:
        """Forget the GPU copies of meshes and materials (after changing one in place)."""
        self._meshes.clear()
        self._materials.clear()

    # ------------------------------------------------------------------ uploads
    def _mesh(self, mesh):
        key = id(mesh)
        hit = self._meshes.get(key)
        if hit is not None and hit[0] is mesh:
            return hit[1]
        _check_mesh(mesh)
        B = self.wgpu.BufferUsage
        verts = np.concatenate([np.asarray(mesh.positions, np.float32), np.asarray(mesh.normals, np.float32),
                                np.asarray(mesh.tangents, np.float32)], axis=1)
        verts = np.ascontiguousarray(verts, dtype=np.float32)
        faces = np.ascontiguousarray(np.asarray(mesh.faces).astype(np.uint32))
        vb = self.device.create_buffer_with_data(data=verts, usage=B.VERTEX)
        ib = self.device.create_buffer_with_data(data=faces, usage=B.INDEX)
        gm = {"vb": vb, "ib": ib, "count": int(faces.size)}
        if len(self._meshes) > 8:
            self._meshes.clear()
        self._meshes[key] = (mesh, gm)
        return gm

    def _texture_2d(self, data: np.ndarray, texture_format: str, interpolation: str = "linear"):
        return upload_texture_2d(self.device, data, texture_format, interpolation)

    def _texture_3d(self, table: np.ndarray):
        nh, nd, npd, _ = table.shape
        rgba = np.concatenate([table, np.ones((nh, nd, npd, 1))], axis=3).astype(np.float16)
        rgba = np.ascontiguousarray(rgba)
        U = self.wgpu.TextureUsage
        tex = self.device.create_texture(size=(npd, nd, nh), dimension="3d", format="rgba16float",
                                         usage=U.TEXTURE_BINDING | U.COPY_DST)
        self.device.queue.write_texture({"texture": tex, "origin": (0, 0, 0), "mip_level": 0}, rgba,
                                        {"offset": 0, "bytes_per_row": npd * 8, "rows_per_image": nd},
                                        (npd, nd, nh))
        return tex

    def _material(self, material, texture_format: str):
        key = (id(material), texture_format)
        hit = self._materials.get(key)
        if hit is not None and hit[0] is material:
            return hit[1]

        if not isinstance(material, (FactoredBRDF, LambertMaterial, TabulatedMaterial, GGXMaterial)):
            raise InputError(f"cannot render a {type(material).__name__}: use a FactoredBRDF, a "
                             f"LambertMaterial, or tabulate the source (render.materials.tabulate)")
        S, d = self.wgpu.ShaderStage, self.device
        encoding = shader_encoding(material, texture_format)
        uni = _material_uniform(material, encoding, texture_format)
        ubuf = d.create_buffer_with_data(data=uni, usage=self.wgpu.BufferUsage.UNIFORM)
        layout_entries = [{"binding": ALPHA_BINDING, "visibility": S.FRAGMENT, "buffer": {"type": "uniform"}}]
        entries = [{"binding": ALPHA_BINDING,
                    "resource": {"buffer": ubuf, "offset": 0, "size": MATERIAL_UNIFORM_BYTES}}]
        textures = []
        if isinstance(material, FactoredBRDF):
            sampler = d.create_sampler(mag_filter="linear", min_filter="linear", mipmap_filter="nearest",
                                       address_mode_u="clamp-to-edge", address_mode_v="clamp-to-edge")
            textures = [self._texture_2d(t, texture_format, material.interpolation) for t in material.textures]
            dim = "2d"
        elif isinstance(material, TabulatedMaterial):
            sampler = d.create_sampler(mag_filter="linear", min_filter="linear", mipmap_filter="nearest",
                                       address_mode_u="repeat", address_mode_v="clamp-to-edge",
                                       address_mode_w="clamp-to-edge")
            textures = [self._texture_3d(material.table)]
            dim = "3d"
        if textures:
            layout_entries.append({"binding": 0, "visibility": S.FRAGMENT, "sampler": {"type": "filtering"}})
            entries.append({"binding": 0, "resource": sampler})
            for k, tex in enumerate(textures):
                layout_entries.append({"binding": 1 + k, "visibility": S.FRAGMENT,
                                       "texture": {"sample_type": "float", "view_dimension": dim}})
                entries.append({"binding": 1 + k, "resource": tex.create_view()})
        skey = material_key(material, encoding) + (("gbuffer",) if material is _GBUFFER_MATERIAL else ())
        pipe = self._pipelines.get(skey)
        if pipe is None:
            pipe = {"group1_layout": d.create_bind_group_layout(entries=layout_entries), "gbuffer": None}
            if material is _GBUFFER_MATERIAL:
                pipe["gbuffer"] = self._build_pipeline(material, pipe["group1_layout"], gbuffer=True)
            self._pipelines[skey] = pipe
        group = d.create_bind_group(layout=pipe["group1_layout"], entries=entries)
        gm = {"pipe": pipe, "group1": group, "keep": (ubuf, textures), "key": skey, "encoding": encoding}
        if len(self._materials) > 16:
            self._materials.clear()
        self._materials[key] = (material, gm)
        return gm

    def _build_pipeline(self, material, group1_layout, *, gbuffer: bool = False, encoding: str = "linear",
                        env=None, env_layout=None, lights=None):
        """The shading pipeline of *material* (or, ``gbuffer``, the G-buffer pass's); with
        *env* (a shader variant of :mod:`brdfactor.render.ibl.shading`) the environment-lit
        one, bind group 2 *env_layout*; *lights* the light count it is specialised to
        (the WGSL override ``LIGHTS``; ``None``: read from the frame)."""
        d = self.device
        module = d.create_shader_module(code=scene_wgsl(material, encoding, env))
        vertex = {
            "module": module, "entry_point": "vs_main",
            "buffers": [{"array_stride": 36, "step_mode": "vertex", "attributes": [
                {"format": "float32x3", "offset": 0, "shader_location": 0},
                {"format": "float32x3", "offset": 12, "shader_location": 1},
                {"format": "float32x3", "offset": 24, "shader_location": 2}]}],
        }
        primitive = {"topology": "triangle-list", "front_face": "ccw", "cull_mode": self.cull}
        depth = {"format": DEPTH_FORMAT, "depth_write_enabled": True, "depth_compare": "less"}
        if gbuffer:  # one material carries the G-buffer pass; the vertex stage is shared
            return d.create_render_pipeline(
                layout=d.create_pipeline_layout(bind_group_layouts=[self._group0_layout]), vertex=vertex,
                primitive=primitive, depth_stencil=depth,
                fragment={"module": module, "entry_point": "fs_gbuffer", "targets": [{"format": GBUFFER_FORMAT}] * 3})
        groups = [self._group0_layout, group1_layout] + ([env_layout] if env is not None else [])
        fragment = {"module": module, "entry_point": "fs_shade",
                    "targets": [{"format": self.hdr_format}, {"format": DISPLAY_FORMAT}]}
        if lights is not None:
            fragment["constants"] = {"LIGHTS": int(lights)}
        return d.create_render_pipeline(
            layout=d.create_pipeline_layout(bind_group_layouts=groups), vertex=vertex, primitive=primitive,
            depth_stencil=depth, multisample={"count": self.msaa}, fragment=fragment)

    def _shade_pipeline(self, material, gmat, variant, n_lights: int):
        """The shading pipeline of a cached material, environment shader variant (``None``:
        none) and light count: specialised to counts up to :data:`SPECIALISED_LIGHTS` (the
        driver unrolls the light loop: with one light, as under an environment with one key
        light, 5–10 % faster frames on lavapipe; equal at 2–8), else one that reads the count
        from the frame."""
        lights = n_lights if n_lights <= SPECIALISED_LIGHTS else None
        key = gmat["key"] + (("env",) + tuple(variant) if variant is not None else ()) + ("lights", lights)
        pipe = self._pipelines.get(key)
        if pipe is None:
            env_layout = self.env_binder().layout(variant) if variant is not None else None
            pipe = self._build_pipeline(material, gmat["pipe"]["group1_layout"], encoding=gmat["encoding"],
                                        env=variant, env_layout=env_layout, lights=lights)
            self._pipelines[key] = pipe
        return pipe

    # ------------------------------------------------------------------ environment
    def lighting(self, env) -> EnvLighting:
        """*env* prepared for real-time shading: an :class:`EnvLighting` as it is, an environment
        spec or :class:`EnvMap` prepared once (:func:`~brdfactor.render.ibl.realtime.prepare_environment`)."""
        if isinstance(env, EnvLighting):
            return env
        key = env if isinstance(env, str) else id(env)
        hit = self._lightings.get(key)
        if hit is None or hit[0] is not env:
            hit = (env, prepare_environment(env, height=self.env_rows))
            if len(self._lightings) > 8:
                self._lightings.clear()
            self._lightings[key] = hit
        return hit[1]

    @property
    def env_method(self) -> str:
        """How a factored material's environment table is chosen (``env_method`` of the constructor)."""
        return self._env_options[2]

    def env_binder(self) -> EnvBinder:
        """The GPU resources of environments and lobe tables (:class:`~brdfactor.render.ibl.envgpu.EnvBinder`)."""
        if self._env_binder is None:
            taps, diffuse, method = self._env_options
            self._env_binder = EnvBinder(self.device, taps=taps, diffuse=diffuse, method=method, rows=self.env_rows)
        return self._env_binder

    # ------------------------------------------------------------------ per frame
    def _group0(self, camera: Camera, lights, exposure: float, operator: str):
        if operator not in OPERATORS:
            raise unknown_choice("tone map", operator, OPERATORS)
        if not (np.isfinite(exposure) and exposure >= 0):
            raise InputError(f"exposure must be a finite number >= 0, got {exposure!r}")
        lights = _as_light_list(lights)
        vp = camera.projection_matrix() @ camera.view_matrix()
        frame = np.zeros(28, np.float32)
        frame[:16] = vp.T.ravel()  # WGSL matrices are column-major
        frame[16:19] = camera.eye
        frame[19] = 1.0
        frame[20] = exposure
        flags = frame[24:28].view(np.uint32)
        flags[0] = len(lights)
        flags[1] = OPERATORS[operator]
        self.device.queue.write_buffer(self._frame_buf, 0, frame)
        ldata = np.zeros((max(len(lights), 1), 8), np.float32)
        for k, li in enumerate(lights):
            ldata[k, :3] = li.position
            ldata[k, 3] = 1.0 if li.kind == "point" else 0.0
            ldata[k, 4:7] = li.intensity
        if self._lights_buf is None or self._lights_buf.size < ldata.nbytes:
            self._lights_buf = self.device.create_buffer(
                size=max(ldata.nbytes, 32 * 16),
                usage=self.wgpu.BufferUsage.STORAGE | self.wgpu.BufferUsage.COPY_DST)
            self._group0_cache = None
        self.device.queue.write_buffer(self._lights_buf, 0, ldata)
        if getattr(self, "_group0_cache", None) is None:
            self._group0_cache = self.device.create_bind_group(layout=self._group0_layout, entries=[
                {"binding": 0, "resource": {"buffer": self._frame_buf, "offset": 0, "size": 112}},
                {"binding": 1, "resource": {"buffer": self._lights_buf, "offset": 0,
                                            "size": self._lights_buf.size}},
            ])
        return self._group0_cache

    def encode(self, mesh, material, camera: Camera, lights, *, exposure: float = 1.0,
               operator: str = "reinhard", texture_format: str | None = None, target_view=None, env=None):
        """Write the uniforms and record one shading pass; returns the command buffer.

        ``target_view`` optionally replaces the display target (it must be ``rgba8unorm``
        of the camera's size; used by the viewer). ``env``: an environment lighting the
        scene too (:meth:`lighting`); its key lights join *lights*.
        """
        tf = texture_format or self.texture_format or (
            material.storage_8bit if isinstance(material, FactoredBRDF) else "unorm8")
        if tf not in TEXTURE_FORMATS:
            raise unknown_choice("texture format", tf, TEXTURE_FORMATS)
        t = self._ensure_targets(int(camera.width), int(camera.height))
        gm, gmat = self._mesh(mesh), self._material(material, tf)
        variant, group2, lights = None, None, _as_light_list(lights)
        if env is not None:
            lighting = self.lighting(env)
            variant, group2 = self.env_binder().bind_group(material, lighting)
            lights = lights + lighting.lights()
        pipeline = self._shade_pipeline(material, gmat, variant, len(lights))
        group0 = self._group0(camera, lights, exposure, operator)
        v = t["views"]
        display = target_view or v["display"]
        clear = {"load_op": "clear", "store_op": "store", "clear_value": (0, 0, 0, 0)}
        if self.msaa > 1:
            colors = [dict(view=v["hdr_ms"], resolve_target=v["hdr"], **clear),
                      dict(view=v["display_ms"], resolve_target=display, **clear)]
            depth_view = v["depth_ms"]
        else:
            colors = [dict(view=v["hdr"], **clear), dict(view=display, **clear)]
            depth_view = v["depth"]
        enc = self.device.create_command_encoder()
        rp = enc.begin_render_pass(color_attachments=colors, depth_stencil_attachment={
            "view": depth_view, "depth_clear_value": 1.0, "depth_load_op": "clear", "depth_store_op": "store"})
        rp.set_pipeline(pipeline)
        rp.set_bind_group(0, group0)
        rp.set_bind_group(1, gmat["group1"])
        if group2 is not None:
            rp.set_bind_group(2, group2)
        rp.set_vertex_buffer(0, gm["vb"])
        rp.set_index_buffer(gm["ib"], "uint32")
        rp.draw_indexed(gm["count"])
        rp.end()
        return enc.finish()

    def _read(self, texture, channels: int, dtype, width: int, height: int) -> np.ndarray:
        bpp = channels * np.dtype(dtype).itemsize
        bpr = (width * bpp + 255) // 256 * 256
        data = self.device.queue.read_texture(
            {"texture": texture, "origin": (0, 0, 0), "mip_level": 0},
            {"offset": 0, "bytes_per_row": bpr, "rows_per_image": height}, (width, height, 1))
        raw = np.frombuffer(data, dtype=np.uint8).reshape(height, -1)[:, :width * bpp]
        return np.ascontiguousarray(raw).view(dtype).reshape(height, width, channels)

    def render(self, mesh, material, camera: Camera, lights, *, exposure: float = 1.0,
               operator: str = "reinhard", texture_format: str | None = None, env=None) -> RenderResult:
        """Render one frame and read it back (display image, HDR radiance, coverage).

        Parameters
        ----------
        mesh : render.mesh.Mesh
        material : FactoredBRDF, LambertMaterial or TabulatedMaterial
        camera : render.scene.Camera
            Its ``width`` × ``height`` is the image size.
        lights : Light or list of Light
            Any number of point and directional lights.
        exposure : float
            Multiplier applied before the tone map.
        operator : {"reinhard", "clamp"}
        texture_format : {"log8", "unorm8", "float16"}, optional
            Overrides the renderer's default for this material.
        env : EnvLighting, EnvMap or environment spec, optional
            Light the scene by this environment too (``"sky"``, a ``.hdr`` file, ...):
            one pass, its key lights added to *lights* (:mod:`brdfactor.render.ibl.realtime`).

        Examples
        --------
        >>> import brdfactor
        >>> from brdfactor.render.meshes import get_mesh
        >>> from brdfactor.render.scene import Camera, Light
        >>> fac = brdfactor.fit("satin", resolution=8, samples=2000, validation=0, progress=False)
        >>> out = Renderer().render(get_mesh("sphere:res=16"), fac, Camera(width=64, height=48), Light())
        >>> out.image.shape, out.image.dtype.name, out.hdr.shape, bool(out.mask.any())
        ((48, 64, 3), 'uint8', (48, 64, 3), True)
        """
        cb = self.encode(mesh, material, camera, lights, exposure=exposure, operator=operator,
                         texture_format=texture_format, env=env)
        self.device.queue.submit([cb])
        t = self._targets
        w, h = t["size"]
        disp = self._read(t["display"], 4, np.uint8, w, h)
        hdr_dtype = np.float16 if self.hdr_format == "rgba16float" else np.float32
        hdr = self._read(t["hdr"], 4, hdr_dtype, w, h).astype(np.float32)
        return RenderResult(image=disp[:, :, :3].copy(), hdr=hdr[:, :, :3].copy(), mask=disp[:, :, 3] > 127)

    def gbuffer(self, mesh, camera: Camera) -> GBuffer:
        """Rasterise the G-buffer (world position, normal, tangent; float32) of *mesh*.

        It is what the shading pass interpolates, pixel for pixel (same vertex stage,
        same frame construction; msaa off).
        """
        t = self._ensure_targets(int(camera.width), int(camera.height), gbuffer=True)
        gm = self._mesh(mesh)
        gmat = self._material(_GBUFFER_MATERIAL, "unorm8")
        group0 = self._group0(camera, [], 1.0, "reinhard")
        v = t["views"]
        clear = {"load_op": "clear", "store_op": "store", "clear_value": (0, 0, 0, 0)}
        enc = self.device.create_command_encoder()
        rp = enc.begin_render_pass(
            color_attachments=[dict(view=v[k], **clear) for k in ("g_position", "g_normal", "g_tangent")],
            depth_stencil_attachment={"view": v["depth"], "depth_clear_value": 1.0,
                                      "depth_load_op": "clear", "depth_store_op": "store"})
        rp.set_pipeline(gmat["pipe"]["gbuffer"])
        rp.set_bind_group(0, group0)
        rp.set_vertex_buffer(0, gm["vb"])
        rp.set_index_buffer(gm["ib"], "uint32")
        rp.draw_indexed(gm["count"])
        rp.end()
        self.device.queue.submit([enc.finish()])
        w, h = t["size"]
        pos, nrm, tan = (self._read(t[k], 4, np.float32, w, h) for k in ("g_position", "g_normal", "g_tangent"))
        return GBuffer(position=pos[:, :, :3].copy(), normal=nrm[:, :, :3].copy(),
                       tangent=tan[:, :, :3].copy(), mask=pos[:, :, 3] > 0.5)

    def wait(self) -> None:
        """Block until the GPU has finished all submitted work.

        ``queue.on_submitted_work_done`` where the wgpu build supports it, else a
        blocking device poll (wgpu-native's ``wgpuDevicePoll(wait=True)``).
        """
        if self._wait_mode is None:
            try:
                self.device.queue.on_submitted_work_done_sync()
                self._wait_mode = "work_done"
                return
            except (TypeError, NotImplementedError, AttributeError):
                self._wait_mode = "poll" if hasattr(self.device, "_poll_wait") else "read"
        if self._wait_mode == "work_done":
            self.device.queue.on_submitted_work_done_sync()
        elif self._wait_mode == "poll":
            self.device._poll_wait()
        else:  # a read-back cannot complete before the work queued before it
            self.device.queue.read_buffer(self._frame_buf, 0, 16)

    def time_frames(self, mesh, material, camera: Camera, lights, *, frames: int = 50, warmup: int = 3,
                    exposure: float = 1.0, operator: str = "reinhard",
                    texture_format: str | None = None, env=None) -> np.ndarray:
        """Render *frames* frames of the same scene; per-frame seconds, ``(frames,)``.

        Each time spans recording, ``queue.submit`` and waiting until the GPU has
        finished (``on_submitted_work_done``); no read-back. ``warmup`` untimed frames
        come first (pipeline creation, uploads).
        """
        if frames < 1:
            raise InputError(f"frames must be >= 1, got {frames}")
        q = self.device.queue
        kw = dict(exposure=exposure, operator=operator, texture_format=texture_format, env=env)
        for _ in range(max(warmup, 0)):
            q.submit([self.encode(mesh, material, camera, lights, **kw)])
            self.wait()
        out = np.empty(frames)
        for k in range(frames):
            t0 = time.perf_counter()
            q.submit([self.encode(mesh, material, camera, lights, **kw)])
            self.wait()
            out[k] = time.perf_counter() - t0
        return out


#: the material whose pipeline carries the G-buffer entry point (any would do: the
#: G-buffer pass uses only the shared vertex stage and frame construction)
_GBUFFER_MATERIAL = LambertMaterial()

