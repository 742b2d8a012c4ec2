r"""Separable BRDF approximations: a sum of products of two texture lookups.

.. math:: f_c(\omega_i, \omega_o) \approx \sum_{k=1}^{K} g_{k,c}\big(m_u(u)\big)\, h_{k,c}\big(m_v(v)\big),
          \qquad (u, v) = \pi(\omega_i, \omega_o)

per RGB channel *c*, with :math:`\pi` a parameterisation (:mod:`.params`: ``wiwo``,
``halfdiff``, ...), :math:`m_u, m_v` hemisphere maps (:mod:`brdfactor.factor.maps`) and
every lookup bilinear with clamp-to-edge exactly as a GPU does it
(:mod:`brdfactor.factor.texture`), as for :class:`~brdfactor.factor.model.FactoredBRDF`.

This is the model of the comparison baselines: the SVD and normalized decomposition
of Kautz & McCool 1999 (:mod:`.kautz1999`, after Fournier 1995) and the non-negative
factorization of Lawrence, Rusinkiewicz & Ramamoorthi 2004 (:mod:`.lawrence2004`).
Terms of an SVD beyond the first are **signed** (texels < 0; a renderer needs signed
textures, e.g. ``snorm8``, and a sum it cannot clamp); the first SVD term of a
positive matrix, the normalized decomposition and NMF are non-negative.

Storage
-------
``texel_count`` counts the texels of all 2K textures (per channel, as
``FactoredBRDF.texel_count``); ``storage_bytes(bits)`` is ``texel_count · 3 · bits/8``
plus one float32 RGB scale per texture (12 bytes each: a texture is stored divided by
its per-channel max |texel|, as unorm or, when signed, snorm). The evaluation charges
a separable model its :attr:`SeparableBRDF.storage_8bit`, ``srgb8``: non-negative
textures as ``rgba8unorm-srgb`` (the GPU decodes before filtering, so the sum stays
linear, and small texels keep a few per cent of precision down to ~1e-2 of the
maximum, ~15 % at 1e-3, instead of rounding to 0 below 1/510);
signed ones as snorm8. A homomorphic ``pqp``
model at 32×32 has 2 textures, 2048 texels; a 1-term separable model at 32×32 has
the same; a K-term one at equal storage uses textures of side
:func:`equal_storage_resolution` (2048, 2K), e.g. 16×16 for K = 4.

File
----
:meth:`SeparableBRDF.save` writes an ``.npz`` (atomically, no pickles) with arrays
``format`` ("brdfactor.separable"), ``version`` (1), ``g`` (K, Hu, Wu, 3), ``h``
(K, Hv, Wv, 3) float64, ``param``, ``maps`` (2 specs), ``name`` and ``meta`` (JSON).
"""
from __future__ import annotations

import json
import math

import numpy as np

from .._io import load_npz, savez_atomic
from .._json import to_jsonable
from ..base.source import BRDFSource
from ..errors import BRDFactorError, FileFormatError, InputError
from ..factor.maps import get_map
from ..factor.texture import bilinear_weights, quantize_float16, quantize_srgb8
from .params import get_param

FORMAT = "brdfactor.separable"
VERSION = 1


def equal_storage_resolution(texel_budget: int, n_textures: int) -> int:
    """Largest square side R with ``n_textures · R² <= texel_budget``.

    E.g. (2048, 2) -> 32, (2048, 4) -> 22, (2048, 8) -> 16: a K-term separable model
    has 2K textures of side about 32/√K at the budget of a 2-texture 32×32 model.
    """
    texel_budget, n_textures = int(texel_budget), int(n_textures)
    if n_textures < 1 or texel_budget < n_textures:
        raise InputError(f"a budget of {texel_budget} texels cannot hold {n_textures} textures")
    r = math.isqrt(texel_budget // n_textures)
    while n_textures * (r + 1) ** 2 <= texel_budget:
        r += 1
    return r


def _stack(textures, what):
    if isinstance(textures, np.ndarray) and textures.ndim == 4:
        textures = list(textures)
    out = []
    for k, t in enumerate(textures):
        t = np.asarray(t, dtype=np.float64)
        if t.ndim == 2:
            t = np.repeat(t[:, :, None], 3, axis=2)
        if t.ndim != 3 or t.shape[2] != 3:
            raise InputError(f"{what}[{k}] must have shape (H, W, 3), got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise InputError(f"{what}[{k}] has non-finite texels")
        out.append(t)
    if not out:
        raise InputError(f"{what}: need at least one term")
    if len({t.shape for t in out}) != 1:
        raise InputError(f"{what}: all terms must have the same shape, got {[t.shape for t in out]}")
    return np.stack(out)


def quantize_texture(tex: np.ndarray, bits) -> np.ndarray:
    """What a texture holds after storage at *bits* (None, 8 / "unorm8", "srgb8" or 16),
    see the module docstring: 8 bits = unorm8 (snorm8 when signed) of tex / max|tex| per
    channel; "srgb8" = an ``rgba8unorm-srgb`` texture of tex / max (decoded before
    filtering, so lookups stay linear; snorm8 when signed, sRGB has no signed format)."""
    if bits in (None, "none", "float32", "float64"):
        return tex
    if bits in (16, "16", "float16"):
        return quantize_float16(tex)
    if bits not in (8, "8", "unorm8", "srgb8"):
        raise InputError(f"quantize must be None, 8 / 'unorm8', 'srgb8' or 16, got {bits!r}")
    m = np.abs(tex).max(axis=(0, 1), keepdims=True)
    m = np.where(m > 0, m, 1.0)
    if bits == "srgb8" and tex.min() >= 0:
        return quantize_srgb8(tex / m) * m
    levels = 255.0 if tex.min() >= 0 else 127.0
    return np.round(tex / m * levels) / levels * m


class SeparableBRDF(BRDFSource):
    """Sum of K products g_k(u)·h_k(v) of texture lookups (see the module docstring).

    Parameters
    ----------
    g : (K, Hu, Wu, 3) array or list of (Hu, Wu, 3) arrays
        Textures read at u (``(H, W)`` grey textures are broadcast to RGB).
    h : (K, Hv, Wv, 3) array or list of (Hv, Wv, 3) arrays
        Textures read at v.
    param : str or Parameterisation
        The parameterisation (u, v) of a pair (:data:`.params.PARAMS`).
    maps : map, str, or a pair of them
        Hemisphere map of the g textures and of the h textures.
    meta : dict
        Provenance and diagnostics (method, time, residuals).
    """

    measured = False
    isotropic = False
    reciprocal = False  # g != h in general: not reciprocal by construction
    #: the 8-bit storage the evaluation charges: sRGB for non-negative textures
    #: (GPU-decoded, linear filtering), snorm8 for signed ones (quantize_texture)
    storage_8bit = "srgb8"

    def __init__(self, g, h, param="wiwo", maps="parabolic", meta: dict | None = None,
                 name: str | None = None):
        self.g = _stack(g, "g")
        self.h = _stack(h, "h")
        if self.g.shape[0] != self.h.shape[0]:
            raise InputError(f"g has {self.g.shape[0]} terms but h has {self.h.shape[0]}")
        self.param = get_param(param)
        if isinstance(maps, (list, tuple)):
            if len(maps) != 2:
                raise InputError(f"need one map or two (for g and h), got {len(maps)}")
            self.maps = (get_map(maps[0]), get_map(maps[1]))
        else:
            self.maps = (get_map(maps),) * 2
        self.meta = dict(meta or {})
        self.name = name or self.meta.get("name", f"separable-{self.param.name}-k{self.terms}")

    # -- shape and storage --
    @property
    def terms(self) -> int:
        return int(self.g.shape[0])

    @property
    def n_textures(self) -> int:
        return 2 * self.terms

    @property
    def signed(self) -> bool:
        """True if any texel is negative (SVD terms beyond the first)."""
        return bool(self.g.min() < 0 or self.h.min() < 0)

    @property
    def texel_count(self) -> int:
        """Total texels over all 2K textures (per channel)."""
        k, hu, wu, _ = self.g.shape
        _, hv, wv, _ = self.h.shape
        return int(k * (hu * wu + hv * wv))

    def storage_bytes(self, bits: int = 8) -> int:
        """Bytes at *bits* per channel, plus a float32 RGB scale per texture."""
        return self.texel_count * 3 * int(bits) // 8 + 12 * self.n_textures

    # -- evaluation --
    def eval(self, wi, wo, *, check: bool = True, quantize=None) -> np.ndarray:
        """Evaluate the sum (see :meth:`BRDFSource.eval`); *quantize* None, 8, "srgb8" or 16
        evaluates with textures as stored at that precision (:func:`quantize_texture`)."""
        if quantize is None:
            return super().eval(wi, wo, check=check)
        g = np.stack([quantize_texture(t, quantize) for t in self.g])
        h = np.stack([quantize_texture(t, quantize) for t in self.h])
        return self._eval_above_horizon(lambda a, b: self._sum(g, h, a, b), wi, wo, check)

    @staticmethod
    def _lookup(stack, st):
        k, hh, ww, _ = stack.shape
        idx, w = bilinear_weights(st, ww, hh)
        flat = stack.reshape(k, hh * ww, 3)
        return np.einsum("nj,knjc->knc", w, flat[:, idx])  # (K, N, 3)

    def _eval(self, wi, wo):
        return self._sum(self.g, self.h, wi, wo)

    def _sum(self, g, h, wi, wo):
        """Σ_k g_k(u) h_k(v) with the given texture stacks, at above-horizon pairs."""
        u, v = self.param.forward(wi, wo)
        gu = self._lookup(g, self.maps[0].forward(u))
        hv = self._lookup(h, self.maps[1].forward(v))
        return np.einsum("knc,knc->nc", gu, hv)

    def info(self) -> dict:
        d = super().info()
        d.update({
            "param": self.param.name, "terms": self.terms, "signed": self.signed,
            "maps": [m.spec() for m in self.maps],
            "resolutions": [list(self.g.shape[1:3]), list(self.h.shape[1:3])],
            "texels": self.texel_count, "storage_bytes_8bit": self.storage_bytes(8),
        })
        d["meta"] = self.meta
        return d

    # -- file --
    def save(self, path):
        """Write this model to an ``.npz`` file, atomically; returns the path."""
        savez_atomic(path, format=np.array(FORMAT), version=np.array(VERSION, dtype=np.int64),
                     g=self.g, h=self.h, param=np.array(self.param.name),
                     maps=np.array([m.spec() for m in self.maps]), name=np.array(self.name),
                     meta=np.array(json.dumps(to_jsonable(self.meta))))
        return path

    @classmethod
    def load(cls, path) -> "SeparableBRDF":
        """Read a file written by :meth:`save`, validated whole (FileFormatError)."""
        z = load_npz(path)
        need = ("format", "version", "g", "h", "param", "maps", "name", "meta")
        missing = [k for k in need if k not in z]
        if missing:
            raise FileFormatError(path, f"not a separable BRDF file (missing {', '.join(missing)})")
        if str(z["format"]) != FORMAT:
            raise FileFormatError(path, f"format is {str(z['format'])!r}, expected {FORMAT!r}")
        if int(z["version"]) != VERSION:
            raise FileFormatError(path, f"unsupported version {int(z['version'])} (this reads {VERSION})")
        for k in ("g", "h"):
            a = z[k]
            if a.dtype.kind != "f" or a.ndim != 4 or a.shape[3] != 3 or 0 in a.shape:
                raise FileFormatError(path, f"{k} must be a float (K, H, W, 3) array, got "
                                            f"{a.dtype} {a.shape}")
        try:
            meta = json.loads(str(z["meta"]))
            maps = [str(m) for m in np.atleast_1d(z["maps"])]
            return cls(z["g"], z["h"], str(z["param"]), maps, meta, str(z["name"]))
        except (BRDFactorError, json.JSONDecodeError, ValueError) as exc:
            raise FileFormatError(path, str(exc)) from None
