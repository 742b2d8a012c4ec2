r"""The BRDF as a matrix over texel-centre directions, and textures from its factors.

For a parameterisation (u, v) and maps :math:`m_u, m_v` at resolutions
:math:`R_u, R_v`, let :math:`u_a` (:math:`a = 1..M_u`) be the directions of the texel
centres of the u map that lie strictly above the horizon, and :math:`v_b` likewise.
The matrix is

.. math:: F_{c,ab} = f_c\big(\omega_i(u_a, v_b),\ \omega_o(u_a, v_b)\big),

evaluated through ``source.eval`` — for scattered measured sources (CURET) that is the
reader's interpolant, since the dense matrix needs a value at every texel pair. A
factorization :math:`F_c \approx G_c H_c` gives the texels of ``g`` and ``h`` at those
texel centres *directly* (a lookup at a texel centre reads exactly that texel), so a
rank-K matrix is reproduced exactly. Texels outside the hemisphere, which bilinear
filtering blends in near the horizon, are filled by :func:`fill_outside`.

Weights :math:`W_{c,ab} \ge 0` of the least-squares fits:

* entries without a valid value — the pair is invalid (a (u, v) that is no
  upper-hemisphere pair, :meth:`.params.Parameterisation.inverse`), f is not finite, or, for
  measured sources, whose non-positive values are invalid measurements by the
  project's convention, f <= 0 — get weight 0 (``invalid_pairs="mask"``) or a
  low-weight continuation of their row (``"fill"``, the fits' default; see
  :func:`sample_matrix`); the counts are in :attr:`BRDFMatrix.counts`;
* optionally ``solid_angle``: the (ωi, ωo) measure of the texel pair,
  :math:`\Delta\Omega_a \Delta\Omega_b\, J(u_a, v_b)` with J the Jacobian of the
  parameterisation (1 for wiwo, :math:`4\,\omega_i\!\cdot h` for half/difference and
  :math:`4\,\omega_o\!\cdot h` for view/half), so the fit minimises the L2 error over the
  4-D domain rather than per texel;
* optionally ``cosine``: :math:`\cos\theta_i \cos\theta_o` (the error as rendered);
* optionally ``relative``: :math:`1/\max(|F_{ab}|, \epsilon)^2`, so the fit minimises
  the *relative* squared error, the homomorphic factorization's criterion (with
  :math:`\epsilon` = :data:`RELATIVE_FLOOR` × the median |f|). Not in the 1999/2004
  papers, which fit absolute values; an option for a like-for-like comparison.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import FitError, InputError
from ..factor.maps import HemisphereMap, get_map
from .options import INVALID_PAIRS, WEIGHT_OPTIONS, SeparableOptions  # noqa: F401 (INVALID_PAIRS re-exported)
from .params import Parameterisation
from .separable import SeparableBRDF

#: relative weight of the row continuation of ``invalid_pairs="fill"``
FILL_WEIGHT = 0.01
#: ``relative=True`` weights 1/max(|f|, this × the median |f|)²
RELATIVE_FLOOR = 1e-3


@dataclass
class TexelGrid:
    """Texel centres of a ``res × res`` map that lie in the upper hemisphere.

    Attributes
    ----------
    index : (M,) int64 flat texel indices ``row * res + col``
    dirs : (M, 3) directions of those centres
    solid_angle : (M,) solid angle of each texel, |dω/(ds dt)| / res²
    """

    map: HemisphereMap
    res: int
    index: np.ndarray
    dirs: np.ndarray
    solid_angle: np.ndarray

    @property
    def inside(self) -> np.ndarray:
        """(res, res) bool: texels that have a value from the fit."""
        m = np.zeros(self.res * self.res, dtype=bool)
        m[self.index] = True
        return m.reshape(self.res, self.res)


def texel_grid(map_, res: int) -> TexelGrid:
    """The :class:`TexelGrid` of map *map_* at resolution *res*."""
    map_ = get_map(map_)
    res = int(res)
    if res < 2:
        raise InputError(f"resolution must be >= 2, got {res}")
    t, s = np.mgrid[0:res, 0:res]
    st = np.stack([(s.ravel() + 0.5) / res, (t.ravel() + 0.5) / res], axis=1)
    dirs = map_.inverse(st)
    ok = map_.inside(st) & (dirs[:, 2] > 1e-9)
    idx = np.flatnonzero(ok)
    return TexelGrid(map_, res, idx, dirs[idx], map_.jacobian(st[idx]) / res ** 2)


@dataclass
class BRDFMatrix:
    """The sampled matrix of a source (see the module docstring).

    Attributes
    ----------
    F : (3, Mu, Mv) float64, 0 where ``W`` is 0
    W : (3, Mu, Mv) float64 weights: 0 at invalid entries (``"mask"``), or the
        low continuation weight there (``"fill"``)
    grid_u, grid_v : TexelGrid
    param : Parameterisation
    counts : dict
        ``pairs``, ``invalid_pairs`` (texel pairs that are no pair), ``nonfinite`` and
        ``nonpositive_measured`` (entries, over the 3 channels), ``filled`` (entries
        given a continuation, over the 3 channels), ``invalid_pairs_mode``.
    """

    F: np.ndarray
    W: np.ndarray
    grid_u: TexelGrid
    grid_v: TexelGrid
    param: Parameterisation
    counts: dict = field(default_factory=dict)


def sample_matrix(source, param="wiwo", map_u="parabolic", res_u: int = 32, map_v=None,
                  res_v: int | None = None, *, chunk: int = 200_000, **weights) -> BRDFMatrix:
    """Sample *source* on texel-centre pairs (see the module docstring).

    *weights* are the matrix options of :class:`~.options.SeparableOptions`:
    ``cosine``, ``solid_angle``, ``relative`` (bools, default False) and
    ``invalid_pairs``: ``"mask"`` gives the entries without a valid value (texel pairs
    that are no upper-hemisphere pair, invalid values) weight 0; ``"fill"`` (default)
    gives them a continuation of each row — the row's valid values, laid out on the v
    map, dilated by :func:`fill_outside` — at weight :data:`FILL_WEIGHT` × the row's
    mean weight. The low-weight continuation keeps signed multi-term fits from taking
    arbitrary values at the texel pairs that bilinear lookups near the validity
    boundary blend in. The v map and resolution default to the u ones.
    """
    options = SeparableOptions.merge(None, weights, allowed=WEIGHT_OPTIONS, what="sample_matrix")
    options = options.replace(param=param, map=map_u, resolution=res_u)
    return build_matrix(source, options, map_v=map_v, res_v=res_v, chunk=chunk)


def build_matrix(source, options: SeparableOptions, *, map_v=None, res_v: int | None = None,
                 chunk: int = 200_000) -> BRDFMatrix:
    """The :class:`BRDFMatrix` of *source* for the matrix options of *options*
    (:func:`sample_matrix`, with the options validated already); the v map and
    resolution default to the u ones."""
    gu = texel_grid(options.map, options.resolution)
    gv = texel_grid(options.map if map_v is None else map_v,
                    options.resolution if res_v is None else res_v)
    pairs = _texel_pairs(options.param, gu, gv)
    f, good, value_counts = _sample_values(source, pairs, chunk)
    f, w = _entry_weights(options, pairs, f, good)
    mu, mv = pairs.shape
    counts = {"pairs": mu * mv, "invalid_pairs": int(np.count_nonzero(~pairs.ok)),
              "invalid_pairs_mode": options.invalid_pairs, **value_counts}
    to3 = lambda x: np.ascontiguousarray(x.reshape(mu, mv, 3).transpose(2, 0, 1))  # noqa: E731
    F, W = to3(f), to3(w)
    if options.invalid_pairs == "fill" and not good.all():
        F, W = _fill_rows(F, W, gv)
        counts["filled"] = int(np.count_nonzero(~good & (W.transpose(1, 2, 0).reshape(-1, 3) > 0)))
    return BRDFMatrix(F, W, gu, gv, options.param, counts)


@dataclass
class _TexelPairs:
    """All (u texel, v texel) pairs, row-major: u texel ``a``, v texel ``b`` of each
    pair, its directions ``wi, wo`` and whether it is a valid pair (``ok``)."""

    grid_u: TexelGrid
    grid_v: TexelGrid
    a: np.ndarray
    b: np.ndarray
    wi: np.ndarray
    wo: np.ndarray
    ok: np.ndarray

    @property
    def shape(self) -> tuple:
        return len(self.grid_u.index), len(self.grid_v.index)


def _texel_pairs(param: Parameterisation, gu: TexelGrid, gv: TexelGrid) -> _TexelPairs:
    mu, mv = len(gu.index), len(gv.index)
    a, b = np.divmod(np.arange(mu * mv), mv)
    wi, wo, ok = param.inverse(gu.dirs[a], gv.dirs[b])
    return _TexelPairs(gu, gv, a, b, wi, wo, ok)


def _sample_values(source, pairs: _TexelPairs, chunk: int):
    """``f (P, 3)`` at the valid pairs (0 elsewhere), the mask ``good (P, 3)`` of valid
    values, and the counts of invalid values; FitError if no value is valid."""
    ok, wi, wo = pairs.ok, pairs.wi, pairs.wo
    f = np.zeros((len(ok), 3))
    sel = np.flatnonzero(ok)
    for s in range(0, len(sel), chunk):
        j = sel[s:s + chunk]
        f[j] = source.eval(wi[j], wo[j], check=False)
    good = ok[:, None] & np.isfinite(f)
    nonfinite = int(np.count_nonzero(ok[:, None] & ~np.isfinite(f)))
    nonpos = 0
    if getattr(source, "measured", False):
        bad = good & (f <= 0)
        nonpos = int(bad.sum())
        good &= ~bad
    if not good.any():
        mu, mv = pairs.shape
        raise FitError(f"{getattr(source, 'name', source)}: no valid value on the "
                       f"{mu}x{mv} texel-pair grid")
    return f, good, {"nonfinite": nonfinite, "nonpositive_measured": nonpos}


def _pair_scale(options: SeparableOptions, pairs: _TexelPairs) -> np.ndarray:
    """The per-pair factor of the weights: solid angle (with the Jacobian) and cosines."""
    gu, gv, a, b = pairs.grid_u, pairs.grid_v, pairs.a, pairs.b
    scale = np.ones(len(a))
    if options.solid_angle:
        jac = np.ones(len(a))
        if options.param.name in ("halfdiff", "halfdiff-rus"):
            jac = 4.0 * np.clip(gv.dirs[b, 2], 0.0, None)          # 4 wi.h = 4 d_z
        elif options.param.name == "viewhalf":
            jac = 4.0 * np.clip(np.einsum("ij,ij->i", gu.dirs[a], gv.dirs[b]), 0.0, None)
        scale *= gu.solid_angle[a] * gv.solid_angle[b] * jac
    if options.cosine:
        scale *= np.clip(pairs.wi[:, 2], 0.0, None) * np.clip(pairs.wo[:, 2], 0.0, None)
    return scale


def _entry_weights(options: SeparableOptions, pairs: _TexelPairs, f, good):
    """``(f, w)``: values zeroed where not valid, and their weights (0 there)."""
    w = good.astype(np.float64)
    w *= _pair_scale(options, pairs)[:, None]
    f = np.where(good, f, 0.0)
    if options.relative:
        floor = RELATIVE_FLOOR * np.median(np.abs(f[good]))
        w /= np.maximum(np.abs(f), floor) ** 2
    return f, w


def _fill_rows(F, W, gv: TexelGrid):
    """Continue each row of F over its entries of weight 0 (see :func:`sample_matrix`)."""
    C, mu, mv = F.shape
    r = gv.res
    known = W > 0
    tex = np.zeros((C, mu, r * r, 1))
    kn = np.zeros((C, mu, r * r), dtype=bool)
    tex[:, :, gv.index, 0] = F
    kn[:, :, gv.index] = known
    tex = fill_outside(tex.reshape(C, mu, r, r, 1), kn.reshape(C, mu, r, r))
    F2 = tex.reshape(C, mu, r * r)[:, :, gv.index]
    cnt = known.sum(axis=2, keepdims=True)
    wrow = np.divide(W.sum(axis=2, keepdims=True), cnt, out=np.zeros((C, mu, 1)), where=cnt > 0)
    W2 = np.where(known, W, FILL_WEIGHT * wrow)
    return np.where(known, F, F2), W2


def fill_outside(tex: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Give unknown texels values: repeatedly set each unknown texel with known
    4-neighbours to their mean (a dilation), until all are known.

    Linear in the known values (so scales commute with it). ``tex`` is
    ``(..., H, W, C)``; ``known`` is ``(H, W)`` bool, or ``(..., H, W)`` for one mask per
    leading index (slices without a known texel are left as they are). Returns a new array.
    """
    tex = np.array(tex, dtype=np.float64)
    known = np.broadcast_to(np.asarray(known, dtype=bool), tex.shape[:-1]).copy()
    if not known.any():
        raise FitError("no texel has a value to fill the texture from")
    some = known.any(axis=(-2, -1), keepdims=True)
    pad = [(0, 0)] * (known.ndim - 2) + [(1, 1), (1, 1)]
    while not (known | ~some).all():
        kp = np.pad(known, pad)
        tp = np.pad(tex * known[..., None], pad + [(0, 0)])
        cnt = (kp[..., :-2, 1:-1].astype(float) + kp[..., 2:, 1:-1] + kp[..., 1:-1, :-2]
               + kp[..., 1:-1, 2:])
        tot = tp[..., :-2, 1:-1, :] + tp[..., 2:, 1:-1, :] + tp[..., 1:-1, :-2, :] + tp[..., 1:-1, 2:, :]
        new = ~known & (cnt > 0)
        tex[new] = tot[new] / cnt[new][:, None]
        known |= new
    return tex


def to_textures(G: np.ndarray, H: np.ndarray, mat: BRDFMatrix, known_u=None, known_v=None):
    """Textures from per-channel factors ``G (3, Mu, K)``, ``H (3, K, Mv)``.

    Rows/columns not in *known_u* / *known_v* ((Mu,) / (Mv,) bool, default all; e.g.
    rows with no valid entry) are treated as unknown and filled like the texels
    outside the hemisphere. Each term is balanced so that max|g_k| = max|h_k| per
    channel. Returns ``g (K, Ru, Ru, 3)``, ``h (K, Rv, Rv, 3)``.
    """
    K = G.shape[2]
    ga = np.sqrt(np.abs(G).max(axis=1))  # (3, K)
    ha = np.sqrt(np.abs(H).max(axis=2))
    s = np.where((ga > 0) & (ha > 0), ha / np.where(ga > 0, ga, 1), 1.0)
    G = G * s[:, None, :]
    H = H / s[:, :, None]
    out = []
    for grid, vals, known in ((mat.grid_u, G.transpose(2, 1, 0), known_u),
                              (mat.grid_v, H.transpose(1, 2, 0), known_v)):
        r = grid.res
        tex = np.zeros((K, r * r, 3))
        kn = np.zeros(r * r, dtype=bool)
        keep = np.ones(len(grid.index), dtype=bool) if known is None else np.asarray(known, bool)
        tex[:, grid.index[keep]] = vals[:, keep]
        kn[grid.index[keep]] = True
        out.append(fill_outside(tex.reshape(K, r, r, 3), kn.reshape(r, r)))
    return out[0], out[1]


def rel_residual(F: np.ndarray, W: np.ndarray, G: np.ndarray, H: np.ndarray) -> float:
    """Weighted relative RMS of a factorization, :math:`\\sqrt{\\sum W (F - GH)^2 / \\sum W F^2}`."""
    den = float(np.sum(W * F * F))
    return float(np.sqrt(np.sum(W * (F - G @ H) ** 2) / den)) if den > 0 else 0.0


def build_model(mat: BRDFMatrix, G: np.ndarray, H: np.ndarray, meta: dict, name=None):
    """A :class:`~.separable.SeparableBRDF` from factors ``G (3, Mu, K)``, ``H (3, K, Mv)``
    of *mat*; rows/columns without weight in some channel are filled from neighbours."""
    known_u = (mat.W.sum(axis=2) > 0).all(axis=0)
    known_v = (mat.W.sum(axis=1) > 0).all(axis=0)
    meta = dict(meta)
    meta.update({"rows_filled": int((~known_u).sum()), "cols_filled": int((~known_v).sum()),
                 "matrix_shape": [int(mat.F.shape[1]), int(mat.F.shape[2])], **mat.counts,
                 "rel_residual": [rel_residual(mat.F[c], mat.W[c], G[c], H[c]) for c in range(3)]})
    g, h = to_textures(G, H, mat, known_u, known_v)
    return SeparableBRDF(g, h, mat.param, (mat.grid_u.map, mat.grid_v.map), meta, name)
