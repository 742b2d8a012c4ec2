r"""The factored BRDF: textures, α, a layout and maps — itself a BRDF source.

.. math:: f(\omega_i, \omega_o) \approx \alpha_c \prod_j T_{t(j),c}\big(m_{t(j)}(\pi_j(\omega_i, \omega_o))\big)

per colour channel *c* — or, generally, an additive diffuse term plus a sum of products
(a layout with terms, :func:`~brdfactor.factor.layout.sum_layout`),

.. math:: f \approx k_{d,c} + \sum_k \alpha_{k,c} \prod_{j \in J_k} T_{t(j),c}(\cdots),

with :math:`k_d \ge 0` (default 0: the 2001 paper's pure product); each lookup bilinear with clamp-to-edge exactly as the
renderer's shader does it (:mod:`brdfactor.factor.texture`). How the four taps combine
is the model's ``interpolation``:

``"linear"``  :math:`T(s) = \sum_k w_k T_k` — a texture of the values, filtered by the
              GPU (the 2001 paper's renderer);
``"log"``     :math:`T(s) = \exp \sum_k w_k \log T_k` — geometric interpolation: exactly
              the model of the homomorphic linear system (:math:`\log f = \log\alpha +
              \sum_j \sum_k w_{jk} \log T_{jk}`), so the fit's least-squares solution *is*
              the best model of its class, with no surrogate gap (a linear lookup of the
              same texels is what :mod:`brdfactor.factor.refine` corrects for). The GPU
              filters 8-bit codes of :math:`\log T` (``log8``) and exponentiates.

Stored textures (``eval(..., quantize=)``, the renderer's ``texture_format``):

==========  ==================================================================
``unorm8``  ``round(255 T)/255``, linear filtering (``rgba8unorm``); ``8`` too
``log8``    8-bit codes of :math:`\log T` per channel range
            (:func:`~brdfactor.factor.texture.encode_log8`), filtered as codes and
            exponentiated: geometric interpolation, uniform relative precision (the
            8-bit storage of ``"log"`` models, :attr:`FactoredBRDF.storage_8bit`)

A format stores one kind of model (:data:`STORAGE_FORMATS`): ``unorm8`` only linear models,
``log8`` only log ones; asking for the other is an error, not a silent change of model.
``float16`` half floats (``rgba16float``); ``16`` too: of the texel values for a
            ``"linear"`` model, of :math:`\log T` for a ``"log"`` one (filtered, then
            exponentiated in the shader)
==========  ==================================================================
"""
from __future__ import annotations

import numpy as np

from .._threads import map_rows
from ..base.source import BRDFSource
from ..errors import InputError, unknown_choice
from . import bfac
from .layout import Layout, lookup_taps, texel_offsets
from .layouts import get_layout
from .maps import get_map
from .report import FitReport
from .texture import LOG8_FLOOR, encode_log8, quantize_float16, quantize_unorm8

#: rows per chunk of a threaded evaluation (:func:`brdfactor._threads.map_rows`)
EVAL_CHUNK = 1 << 15

#: texture encodings of ``eval(..., quantize=)`` besides None (float)
ENCODINGS = ("unorm8", "log8", "float16")
#: how a lookup combines its 4 taps (module docstring)
INTERPOLATIONS = ("linear", "log")
#: the 8-bit storage of a model of each interpolation
STORAGE_8BIT = {"linear": "unorm8", "log": "log8"}
#: the texture formats that store a model of each interpolation (a format of the other
#: kind would filter different quantities: a different model, so it is refused)
STORAGE_FORMATS = {"linear": ("unorm8", "float16"), "log": ("log8", "float16")}
#: bytes per texture of the log8 decode parameters (lo, span: 3 + 3 float32)
LOG8_PARAM_BYTES = 24


def _alphas(alpha, n_terms: int) -> np.ndarray:
    """α as ``(K, 3)``: a scalar or (3,) for one product, (K, 3) for a sum of K."""
    a = np.asarray(alpha, dtype=np.float64)
    if a.ndim == 2:
        if a.shape != (n_terms, 3):
            raise InputError(f"alpha must have shape ({n_terms}, 3) for {n_terms} terms, got {a.shape}")
        return a.copy()
    if n_terms != 1:
        raise InputError(f"a sum of {n_terms} products needs alpha of shape ({n_terms}, 3), got {a.shape}")
    return np.broadcast_to(a, (3,)).copy()[None, :]


def encoding_name(quantize) -> str | None:
    """Canonical encoding of a ``quantize`` argument: None (float), "unorm8", "log8" or "float16"."""
    if quantize in (None, "none", "float32", "float64"):
        return None
    if quantize in (8, "8", "unorm8"):
        return "unorm8"
    if quantize in (16, "16", "float16"):
        return "float16"
    if quantize == "log8":
        return "log8"
    raise InputError(f"quantize must be None, 8 / 'unorm8', 'log8' or 16 / 'float16', got {quantize!r}")


class FactoredBRDF(BRDFSource):
    """A product of texture lookups (McCool, Ang & Ahmad 2001).

    Parameters
    ----------
    textures : list of (H, W, 3) arrays
        One per texture of the layout; values > 0, normally in (0, 1] (each divided
        by its maximum, the scale folded into ``alpha``).
    alpha : (3,) array, or (K, 3) for a sum of K products
        Per-channel scale α of each term (sr⁻¹); :attr:`alphas` is always ``(K, 3)``.
    layout : Layout or str
        Which texture each factor reads at which projection (default ``"pqp"``).
    maps : HemisphereMap, str, or list of them
        The hemisphere map of each texture (one for all, or one per texture).
    meta : dict
        Provenance and diagnostics (source, λ, solver, errors, times).
    interpolation : {"linear", "log"}
        How a lookup combines its bilinear taps (module docstring).
    kd : (3,) array, optional
        Additive diffuse term k_d ≥ 0 (sr⁻¹), default 0.

    Examples
    --------
    Constant textures of ½ in the pqp layout give α·p·q·p = α/8 everywhere above the
    horizon; ``eval`` takes ``(N, 3)`` unit directions and returns ``(N, 3)`` RGB:

    >>> import numpy as np
    >>> fac = FactoredBRDF([np.full((4, 4, 3), 0.5)] * 2, alpha=[1.0, 2.0, 4.0], interpolation="log")
    >>> fac.eval([[0.0, 0.0, 1.0]], [[0.6, 0.0, 0.8]])
    array([[0.125, 0.25 , 0.5  ]])
    >>> fac.storage_8bit, fac.texel_count
    ('log8', 32)
    """

    measured = False

    def __init__(self, textures, alpha, layout="pqp", maps="parabolic", meta: dict | None = None,
                 name: str | None = None, interpolation: str = "linear", kd=None):
        if interpolation not in INTERPOLATIONS:
            raise unknown_choice("interpolation", interpolation, INTERPOLATIONS)
        self.interpolation = interpolation
        self.layout: Layout = get_layout(layout)
        textures = [np.asarray(t, dtype=np.float64) for t in textures]
        textures = [t[:, :, None].repeat(3, axis=2) if t.ndim == 2 else t for t in textures]
        if len(textures) != self.layout.n_textures:
            raise InputError(f"layout {self.layout.name} needs {self.layout.n_textures} textures, "
                             f"got {len(textures)}")
        for k, t in enumerate(textures):
            if t.ndim != 3 or t.shape[2] != 3:
                raise InputError(f"texture {k} must have shape (H, W, 3), got {t.shape}")
            if not np.all(np.isfinite(t)):
                raise InputError(f"texture {k} has non-finite texels")
        self.textures = textures
        self.alphas = _alphas(alpha, self.layout.n_terms)
        self.kd = np.zeros(3) if kd is None else np.broadcast_to(np.asarray(kd, dtype=np.float64), (3,)).copy()
        if not np.all(np.isfinite(self.kd)) or np.any(self.kd < 0):
            raise InputError(f"kd must be 3 finite numbers >= 0, got {self.kd.tolist()}")
        if isinstance(maps, (list, tuple)):
            self.maps = [get_map(m) for m in maps]
        else:
            self.maps = [get_map(maps)] * self.layout.n_textures
        if len(self.maps) != self.layout.n_textures:
            raise InputError(f"need {self.layout.n_textures} maps, got {len(self.maps)}")
        self.meta = dict(meta or {})
        self.name = name or self.meta.get("name", f"factored-{self.layout.name}")
        self.reciprocal = self.layout.reciprocal or self._reciprocal_by_maps()
        # a factored model is anisotropic in general; isotropic when every map is polar
        self.isotropic = all(m.dims == 1 for m in self.maps)

    def _reciprocal_by_maps(self) -> bool:
        """A ``d`` factor on a polar map reads θd, which swapping ωi and ωo keeps: reciprocal
        when the rest is (the textures read at ωi and at ωo the same multiset)."""
        if any(self.maps[t].dims != 1 for p, t in self.layout.factors if p == "d"):
            return False
        rest = [(p, t) for p, t in self.layout.factors if p != "d"]
        return sorted(t for p, t in rest if p == "wi") == sorted(t for p, t in rest if p == "wo")

    @property
    def alpha(self) -> np.ndarray:
        """α ``(3,)`` of a single product; a sum of products has one per term (:attr:`alphas`)."""
        if self.alphas.shape[0] != 1:
            raise InputError(f"{self.name!r} is a sum of {self.alphas.shape[0]} products with one α per "
                             "term: use .alphas (K, 3)")
        return self.alphas[0]

    def term_models(self) -> list:
        """Each product term alone as a single-product :class:`FactoredBRDF` (its textures,
        maps and α; no kd): ``[self]`` for a product without kd."""
        lay = self.layout
        if lay.n_terms == 1 and not self.has_kd:
            return [self]
        out = []
        for k in range(lay.n_terms):
            texs = lay.term_textures(k)
            out.append(FactoredBRDF([self.textures[t] for t in texs], self.alphas[k], lay.term_layout(k),
                                    [self.maps[t] for t in texs], name=f"{self.name} [term {k + 1}]",
                                    interpolation=self.interpolation))
        return out

    def formula(self) -> str:
        """The model as text, e.g. ``kd + α·p(wi)·q(h)·p(wo) + α₂·p2(wi)·r2(d)``."""
        names, terms = self.layout.texture_names, self.layout.term_of_factor()
        parts = []
        for k in range(self.layout.n_terms):
            lookups = [f"{names[t]}({p})" for (p, t), kk in zip(self.layout.factors, terms) if kk == k]
            parts.append("·".join([f"α{'' if k == 0 else k + 1}"] + lookups))
        return " + ".join((["kd"] if self.has_kd else []) + parts)

    @property
    def has_kd(self) -> bool:
        """True when the additive diffuse term is not zero (it is then stored and shaded)."""
        return bool(np.any(self.kd > 0))

    @property
    def report(self) -> FitReport | None:
        """The typed diagnostics of the fit that made this model (:class:`FitReport`,
        read from ``meta``), or None for a model not made by a fit."""
        return FitReport.from_meta(self.meta)

    # -- lookups --
    def lookups(self, wi: np.ndarray, wo: np.ndarray):
        """Bilinear taps of every factor: list of ``(texture index, idx (N,4), w (N,4))``,
        ``idx`` the texel of that texture (:func:`~brdfactor.factor.layout.lookup_taps`
        less the texture's offset)."""
        idx, w = self._taps(wi, wo)
        off = texel_offsets(self._sizes)
        return [(t, idx[4 * j:4 * j + 4].T - off[t], w[4 * j:4 * j + 4].T)
                for j, (_, t) in enumerate(self.layout.factors)]

    @property
    def _sizes(self) -> list:
        return [t.shape[:2] for t in self.textures]

    def _taps(self, wi, wo):
        """:func:`~brdfactor.factor.layout.lookup_taps` of this model's factors and textures."""
        return lookup_taps(self.layout.factors, self.maps, self._sizes, wi, wo)

    def _textures(self, enc):
        if enc is None:
            return self.textures
        if enc == "unorm8":
            return [quantize_unorm8(t) for t in self.textures]
        return [quantize_float16(t) for t in self.textures]

    def check_format(self, texture_format) -> str:
        """The canonical name of *texture_format* if it stores this model (:data:`STORAGE_FORMATS`),
        else InputError naming the formats that do."""
        enc = encoding_name(texture_format)
        ok = STORAGE_FORMATS[self.interpolation]
        if enc not in ok:
            raise InputError(f"texture format {texture_format!r} cannot store {self.name!r}: a "
                             f"{self.interpolation!r}-interpolated model is stored as "
                             f"{' or '.join(ok)}")
        return enc

    def log_textures(self) -> list:
        """``log T`` of every texture (floored at :data:`~brdfactor.factor.texture.LOG8_FLOOR`):
        the quantity a ``"log"`` model interpolates."""
        return [np.log(np.maximum(t, LOG8_FLOOR)) for t in self.textures]

    def log8(self) -> list:
        """The ``log8`` storage of every texture: ``(codes (H, W, 3) uint8, lo (3,), span (3,))``
        (:func:`~brdfactor.factor.texture.encode_log8`)."""
        return [encode_log8(t) for t in self.textures]

    def eval(self, wi, wo, *, check: bool = True, quantize=None) -> np.ndarray:
        """Evaluate the product (see :meth:`BRDFSource.eval`).

        Parameters
        ----------
        quantize : None, 8 / "unorm8", "log8" or 16 / "float16"
            Evaluate with the textures as a texture of that format holds them and
            the GPU filters them (module docstring): what the renderer computes. The
            format must store this model's interpolation (:meth:`check_format`).
        """
        if quantize in (None, "none", "float32", "float64"):
            return super().eval(wi, wo, check=check)
        enc = self.check_format(quantize)
        if enc == "log8":
            table = self._table(self._log8_decoded())
            return self._eval_above_horizon(lambda a, b: self._log_rows(table, a, b), wi, wo, check)
        if self.interpolation == "log":  # float16 of log T
            table = self._table([quantize_float16(lt) for lt in self.log_textures()])
            return self._eval_above_horizon(lambda a, b: self._log_rows(table, a, b), wi, wo, check)
        table = self._table(self._textures(enc))
        return self._eval_above_horizon(lambda a, b: self._linear_rows(table, a, b), wi, wo, check)

    def eval_float_and_8bit(self, wi, wo) -> tuple:
        """``(eval(wi, wo), eval(wi, wo, quantize=storage_8bit))`` of trusted directions,
        sharing the texture lookups (the error reports compute both)."""
        if self.interpolation != "log":
            return (self.eval(wi, wo, check=False), self.eval(wi, wo, check=False, quantize=self.storage_8bit))
        # one table of 6 channels: float log T | decoded log8 codes
        table = np.concatenate([self._table(self.log_textures()), self._table(self._log8_decoded())])
        both = self._eval_above_horizon(lambda a, b: self._log_rows(table, a, b), wi, wo, False, width=6)
        return both[:, :3], both[:, 3:]

    def _log8_decoded(self) -> list:
        """The ``log8`` storage decoded, ``lo + span · codes/255`` per texel: since the four
        weights of a bilinear lookup sum to 1, filtering these equals the shader's
        ``lo + span · filter(codes/255)``."""
        return [lo + span * (c / 255.0) for c, lo, span in self.log8()]

    @staticmethod
    def _table(textures) -> np.ndarray:
        """``(C, texels)``: the textures' ``(H, W, C)`` values concatenated in texture
        order (the texel index of :func:`~brdfactor.factor.layout.lookup_taps`), one
        contiguous row per channel (gathers from a table that stays in cache)."""
        flat = [np.reshape(t, (-1, np.shape(t)[-1])) for t in textures]
        return np.ascontiguousarray(np.concatenate(flat).T, dtype=np.float64)

    def _lookups(self, table, wi, wo) -> list:
        r"""Bilinear lookups of every factor in *table* (:meth:`_table`): one ``(C, N)``
        array per factor, :math:`\sum_{k=1}^4 w_{jk}\, T_c[\mathrm{idx}_{jk}]`."""
        idx, w = self._taps(wi, wo)
        out = []
        for j in range(len(self.layout.factors)):
            ij, wj = idx[4 * j:4 * j + 4], w[4 * j:4 * j + 4]
            s = np.empty((table.shape[0], wi.shape[0]))
            for c in range(table.shape[0]):
                np.einsum("kn,kn->n", wj, table[c].take(ij), out=s[c])
            out.append(s)
        return out

    def _constants(self, channels: int):
        """α of each term, ``(K, C, 1)``, and kd ``(C,)``, for a table of *channels* (3 or
        6: float | 8-bit) channels."""
        reps = channels // 3
        return np.tile(self.alphas, (1, reps))[:, :, None], np.tile(self.kd, reps)

    def _log_rows(self, table, wi, wo):
        """:meth:`_log_product` in row chunks shared out between the cores."""
        return self._rows(self._log_product, table, wi, wo)

    def _linear_rows(self, table, wi, wo):
        """:meth:`_linear_product` in row chunks shared out between the cores."""
        return self._rows(self._linear_product, table, wi, wo)

    @staticmethod
    def _rows(product, table, wi, wo):
        out = np.empty((wi.shape[0], table.shape[0]))
        map_rows(lambda s, e: product(table, wi[s:e], wo[s:e]), wi.shape[0], EVAL_CHUNK, out)
        return out

    def _log_product(self, table, wi, wo):
        """kd + Σ_k α_k exp Σ_{j ∈ J_k} lookup_j of a table of log T (the float ``"log"``
        model, or the decoded 8-bit codes): ``(N, C)``."""
        alphas, kd = self._constants(table.shape[0])
        g = [np.log(np.maximum(a, 1e-300)) + np.zeros((1, wi.shape[0])) for a in alphas]
        for k, s in zip(self.layout.term_of_factor(), self._lookups(table, wi, wo)):
            g[k] += s
        return self._sum((np.exp(gk) for gk in g), kd).T

    def _sum(self, terms, kd):
        """kd + the sum of the term values (kd added only when nonzero: a pure product keeps
        its exact arithmetic)."""
        f = None
        for term in terms:
            f = term if f is None else f + term
        return f + kd[:, None] if self.has_kd else f

    @property
    def storage_8bit(self) -> str:
        """The 8-bit texture format of this model: ``log8`` for ``"log"``
        interpolation, ``unorm8`` for ``"linear"`` (what the evaluation charges and the
        renderer and export use by default)."""
        return STORAGE_8BIT[self.interpolation]

    def _eval(self, wi, wo):
        if self.interpolation == "log":
            return self._log_rows(self._table(self.log_textures()), wi, wo)
        return self._linear_rows(self._table(self.textures), wi, wo)

    def _linear_product(self, table, wi, wo):
        """kd + Σ_k α_k ∏_{j ∈ J_k} lookup_j of a table of the texel values (the ``"linear"``
        model): ``(N, C)``."""
        alphas, kd = self._constants(table.shape[0])
        f = [a + np.zeros((1, wi.shape[0])) for a in alphas]
        for k, s in zip(self.layout.term_of_factor(), self._lookups(table, wi, wo)):
            f[k] *= s
        return self._sum(f, kd).T

    # -- storage --
    @property
    def texel_count(self) -> int:
        """Total texels over all textures (per channel)."""
        return int(sum(t.shape[0] * t.shape[1] for t in self.textures))

    def save(self, path, **kw):
        """Write this model to a ``.bfac`` factor file (:func:`brdfactor.factor.bfac.save`)."""
        return bfac.save(self, path, **kw)

    def storage_bytes(self, bits: int = 8, encoding: str | None = None) -> int:
        """Bytes of RGB texture storage at *bits* per channel, plus α (3 float32 per term),
        plus kd (3 float32) when it is not zero, plus the decode parameters when the
        encoding is ``log8`` (at 8 bits the default encoding is :attr:`storage_8bit`)."""
        enc = self.check_format(encoding) if encoding else (self.storage_8bit if int(bits) == 8 else None)
        extra = LOG8_PARAM_BYTES * self.layout.n_textures if enc == "log8" else 0
        constants = 12 * self.alphas.shape[0] + (12 if self.has_kd else 0)
        return self.texel_count * 3 * int(bits) // 8 + constants + extra

    def info(self) -> dict:
        d = super().info()
        d.update({
            "layout": self.layout.to_dict(),
            "maps": [m.spec() for m in self.maps],
            "resolutions": [list(t.shape[:2]) for t in self.textures],
            "alpha": self.alphas.tolist() if self.alphas.shape[0] > 1 else self.alphas[0].tolist(),
            "kd": self.kd.tolist(),
            "texels": self.texel_count,
            "interpolation": self.interpolation,
            "storage_8bit": self.storage_8bit,
            "storage_bytes_8bit": self.storage_bytes(8),
        })
        d["meta"] = self.meta
        return d
