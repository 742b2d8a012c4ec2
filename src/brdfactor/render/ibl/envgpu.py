"""GPU resources of the environment term: textures, uniforms and bind group 2.

:class:`EnvBinder` uploads an :class:`~.realtime.EnvLighting` (its prefiltered layers; for the
split-sum GGX material its GGX layers and the DFG table) and a factored material's lobe
table (:mod:`.lobes`, fitted on first use and cached per material), and makes the bind
group of :mod:`.shading` for a (material, environment) pair. GPU copies are cached while
the same objects are passed again.
"""
from __future__ import annotations

import numpy as np

from ..._optional import require
from .ggx import DFG_RES, GGX_LAYERS, dfg_table, ggx_stack
from .shading import ENV_UNIFORM_BYTES, env_kind, env_uniform, table_views
from .prefilter import DEFAULT_HEIGHT
from .tables import fit_env_table

#: float16 range: prefiltered radiance above it is clipped on upload
HALF_MAX = 65504.0


def _rgba16(data: np.ndarray) -> np.ndarray:
    """``(..., C <= 4)`` -> contiguous RGBA float16 (missing channels 1), clipped to the float16 range."""
    a = np.asarray(data, dtype=np.float64)
    if a.shape[-1] < 4:
        a = np.concatenate([a, np.ones(a.shape[:-1] + (4 - a.shape[-1],))], axis=-1)
    return np.ascontiguousarray(np.clip(a, -HALF_MAX, HALF_MAX).astype(np.float16))


class EnvBinder:
    """Bind group 2 of the environment term for (material, environment) pairs."""

    def __init__(self, device, *, taps=1, diffuse: str = "sh", method: str = "auto", rows: int = DEFAULT_HEIGHT):
        self.wgpu = require("wgpu", "GPU rendering")
        self.device = device
        self.taps, self.diffuse, self.method, self.rows = taps, diffuse, method, int(rows)
        self._layouts, self._tables, self._envs, self._groups = {}, {}, {}, {}
        self.layer_sampler = device.create_sampler(mag_filter="linear", min_filter="linear", mipmap_filter="nearest",
                                                   address_mode_u="repeat", address_mode_v="clamp-to-edge",
                                                   address_mode_w="clamp-to-edge")
        self.table_sampler = device.create_sampler(mag_filter="linear", min_filter="linear", mipmap_filter="nearest",
                                                   address_mode_u="clamp-to-edge", address_mode_v="clamp-to-edge")

    # -- uploads --
    def _texture(self, data: np.ndarray, layers: bool = False):
        """An rgba16float texture of ``(H, W, C)`` data, or of ``(N, H, W, C)``: a 3-D texture
        (*layers*, the prefiltered stack) or else a 2-D array (the FIS weights)."""
        a = _rgba16(data)
        stacked = a.ndim == 4
        n, h, w = (a.shape[0], a.shape[1], a.shape[2]) if stacked else (1, a.shape[0], a.shape[1])
        U = self.wgpu.TextureUsage
        tex = self.device.create_texture(size=(w, h, n), format="rgba16float", dimension="3d" if layers else "2d",
                                         usage=U.TEXTURE_BINDING | U.COPY_DST)
        self.device.queue.write_texture({"texture": tex, "origin": (0, 0, 0), "mip_level": 0}, a,
                                        {"offset": 0, "bytes_per_row": w * 8, "rows_per_image": h}, (w, h, n))
        view = tex.create_view(dimension="2d-array") if stacked and not layers else tex.create_view()
        return tex, view

    def table(self, material):
        """The lobe table or FIS taps of a factored *material* (:mod:`.tables`; fitted once, cached)."""
        key = (id(material), self.taps, self.method)
        hit = self._tables.get(key)
        if hit is None or hit[0] is not material:
            table = fit_env_table(material, taps=self.taps, method=self.method, rows=self.rows)
            hit = (material, table, [self._texture(t) for t in table.textures()])
            if len(self._tables) > 16:
                self._tables.clear()
            self._tables[key] = hit
        return hit[1], [view for _, view in hit[2]]

    def _environment(self, lighting, kind: str):
        """The layer texture (GGX layers for the GGX material) of *lighting*, and its layer count."""
        key = (id(lighting.stack), kind == "ggx")
        hit = self._envs.get(key)
        if hit is None or hit[0] is not lighting.stack:
            layers = ggx_stack(lighting.pixels) if kind == "ggx" else lighting.stack
            extra = [self._texture(dfg_table())] if kind == "ggx" else []
            hit = (lighting.stack, self._texture(layers, layers=True), layers.shape[0], extra)
            if len(self._envs) > 8:
                self._envs.clear()
            self._envs[key] = hit
        return hit[1][1], hit[2], [view for _, view in hit[3]]

    # -- bind group 2 --
    def variant(self, material) -> tuple:
        """``(kind, taps, diffuse, planar, method)`` of the shader variant for *material*."""
        kind = env_kind(material)
        if kind != "factored":
            return (kind, 1, "sh", False, "lobe")
        table = self.table(material)[0]
        if table.method == "fis":
            return (kind, 1, "sh", False, "fis")
        return (kind, table.taps, self.diffuse, table.planar, "lobe")

    def layout(self, variant: tuple):
        """The bind group layout of a shader variant (cached)."""
        hit = self._layouts.get(variant)
        if hit is None:
            kind, taps, _, planar, method = variant
            S = self.wgpu.ShaderStage.FRAGMENT
            entries = [{"binding": 0, "visibility": S, "sampler": {"type": "filtering"}},
                       {"binding": 1, "visibility": S,
                        "texture": {"sample_type": "float", "view_dimension": "3d"}},
                       {"binding": 2, "visibility": S, "buffer": {"type": "uniform"}}]
            views = {"lambert": [], "ggx": ["2d"], "factored": table_views(taps, planar, method)}[kind]
            if views:
                entries.append({"binding": 3, "visibility": S, "sampler": {"type": "filtering"}})
            entries += [{"binding": 4 + k, "visibility": S, "texture": {"sample_type": "float", "view_dimension": d}}
                        for k, d in enumerate(views)]
            hit = self.device.create_bind_group_layout(entries=entries)
            self._layouts[variant] = hit
        return hit

    def bind_group(self, material, lighting):
        """Bind group 2 for *material* under *lighting* (uniform rewritten for its rotation)."""
        variant = self.variant(material)
        layers, n_layers, extra = self._environment(lighting, variant[0])
        table, views = self.table(material) if variant[0] == "factored" else (None, extra)
        key = (id(material), id(lighting.stack), variant)
        hit = self._groups.get(key)
        if hit is None or hit[0] is not material or hit[1] is not lighting.stack:
            B = self.wgpu.BufferUsage
            buf = self.device.create_buffer(size=ENV_UNIFORM_BYTES, usage=B.UNIFORM | B.COPY_DST)
            entries = [{"binding": 0, "resource": self.layer_sampler}, {"binding": 1, "resource": layers},
                       {"binding": 2, "resource": {"buffer": buf, "offset": 0, "size": ENV_UNIFORM_BYTES}}]
            if views:
                entries.append({"binding": 3, "resource": self.table_sampler})
            entries += [{"binding": 4 + k, "resource": v} for k, v in enumerate(views)]
            group = self.device.create_bind_group(layout=self.layout(variant), entries=entries)
            hit = (material, lighting.stack, group, buf)
            if len(self._groups) > 32:
                self._groups.clear()
            self._groups[key] = hit
        shrink = table.shrink if table is not None else 1.0
        self.device.queue.write_buffer(hit[3], 0, env_uniform(lighting.rotation, n_layers - 1, lighting.sh, shrink))
        return variant, hit[2]

    def nbytes(self, material, lighting) -> dict:
        """Bytes of each table the GPU holds for *material* under *lighting*."""
        kind = env_kind(material)
        out = dict(lighting.nbytes)
        if kind == "factored":
            table = self.table(material)[0]
            out["fis_taps" if table.method == "fis" else "view_table"] = table.nbytes
        elif kind == "ggx":
            h = lighting.stack.shape[1]
            out["stack"] = GGX_LAYERS * h * 2 * h * 8
            out["dfg"] = DFG_RES ** 2 * 8
        else:
            out = {"sh": out["sh"], "key_lights": out["key_lights"]}
        return out
