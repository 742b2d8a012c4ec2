r"""The linear system of homomorphic factorization (McCool, Ang & Ahmad 2001, §3).

Taking logs of :math:`f(\omega_i,\omega_o) \approx \alpha \prod_j T_{t(j)}(\pi_j)`
and letting :math:`x` hold the log texel values of every texture (plus
:math:`x_\alpha = \log\alpha` as the last unknown), each sample *s* gives one row

.. math:: a_s^\top x = \log f_s, \qquad
          a_s = \sum_j \sum_{k=1}^{4} w_{sjk}\, e_{\,\mathrm{off}(t(j)) + i_{sjk}} + e_\alpha ,

where :math:`(i_{sjk}, w_{sjk})` are the four bilinear taps (texel centres,
clamp-to-edge: exactly :func:`brdfactor.factor.texture.bilinear_weights`) of factor
*j*; factors that share a texture (pqp's p read at ωi and at ωo) add into the same
columns. With per-sample weights :math:`c_s` the data part of the normal equations is

.. math:: G = \sum_s c_s\, a_s a_s^\top, \qquad r = \sum_s c_s\, a_s \log f_s ,

accumulated here in one streaming pass over chunks of samples (memory independent
of the number of samples). Unknown ordering: texture 0's texels row-major
(``row * W + col``, t along rows), then texture 1, ..., then :math:`\log\alpha`.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .._threads import cores
from .layout import Layout, lookup_taps, texel_offsets
from .layouts import get_layout
from .maps import get_map

#: samples per chunk of the streaming passes
CHUNK = 1 << 15


@dataclass
class Problem:
    """Unknowns of one factorization: layout, maps and texture sizes.

    Attributes
    ----------
    layout : Layout
    maps : list of HemisphereMap, one per texture
    sizes : list of (H, W), one per texture
    """

    layout: Layout
    maps: list
    sizes: list

    @classmethod
    def make(cls, layout, maps, resolution) -> "Problem":
        """A problem from a layout (or its spec), map(s) and resolution(s): a scalar
        resolution R is an R×R texture for a 2-D map and a row of R texels (1×R) for a
        polar (1-D) map; a list (or tuple) gives one entry per texture, each R or (H, W)."""
        layout = get_layout(layout)
        nt = layout.n_textures
        maps = [get_map(m) for m in maps] if isinstance(maps, (list, tuple)) else [get_map(maps)] * nt
        if isinstance(resolution, (list, tuple)):
            res = list(resolution)
        else:
            res = [resolution] * nt
        sizes = []
        for r, m in zip(res, maps):
            h, w = ((1 if m.dims == 1 else r), r) if np.isscalar(r) else tuple(r)
            sizes.append((int(h), int(w)))
        return cls(layout, maps, sizes)

    def terms(self) -> list:
        """One single-product :class:`Problem` per term of a sum layout (``[self]`` for a product)."""
        if self.layout.n_terms == 1:
            return [self]
        out = []
        for k in range(self.layout.n_terms):
            texs = self.layout.term_textures(k)
            out.append(Problem(self.layout.term_layout(k), [self.maps[t] for t in texs],
                               [self.sizes[t] for t in texs]))
        return out

    @property
    def offsets(self) -> np.ndarray:
        """First unknown of each texture, and the total texel count at the end."""
        return texel_offsets(self.sizes)

    @property
    def n_texels(self) -> int:
        return int(self.offsets[-1])

    @property
    def n_unknowns(self) -> int:
        """Texels plus log α."""
        return self.n_texels + 1

    @property
    def n_taps(self) -> int:
        return 4 * len(self.layout.factors) + 1

    def scaled(self, factor: float) -> "Problem":
        """The same problem at resolution × *factor* (at least 2 texels a side)."""
        sizes = [(1 if h == 1 else max(2, int(round(h * factor))), max(2, int(round(w * factor))))
                 for h, w in self.sizes]  # a 1-D texture stays one row
        return Problem(self.layout, self.maps, sizes)

    def split(self, x: np.ndarray):
        """Unknown vector(s) ``(n_unknowns, ...)`` -> (list of (H, W, ...) log textures, log α)."""
        off = self.offsets
        texs = [x[off[t]:off[t + 1]].reshape((h, w) + x.shape[1:]) for t, (h, w) in enumerate(self.sizes)]
        return texs, x[self.n_texels]


def taps(problem: Problem, wi: np.ndarray, wo: np.ndarray):
    """Rows :math:`a_s` of the data part of the system, as taps (tap-major layout).

    Parameters
    ----------
    wi, wo : (N, 3) arrays

    Returns
    -------
    idx : (4F, N) int64
        Texel unknown index of each bilinear tap, factor by factor (F factors).
    w : (4F, N) float64
        Its weight. The log α column (weight 1 in every row) is implicit.
    """
    return lookup_taps(problem.layout.factors, problem.maps, problem.sizes, wi, wo)


def rows_matrix(idx: np.ndarray, w: np.ndarray, n_unknowns: int) -> sp.csr_matrix:
    """The rows ``a_s`` (texel taps plus the log α column) as CSR ``(N, n_unknowns)``,
    duplicate taps summed."""
    k, n = idx.shape
    cols = np.empty((n, k + 1), dtype=np.int64)
    vals = np.empty((n, k + 1))
    cols[:, :k] = idx.T
    vals[:, :k] = w.T
    cols[:, k] = n_unknowns - 1
    vals[:, k] = 1.0
    indptr = np.arange(0, n * (k + 1) + 1, k + 1, dtype=np.int64)
    a = sp.csr_matrix((vals.ravel(), cols.ravel(), indptr), shape=(n, n_unknowns))
    a.sum_duplicates()
    return a


_PAIRS: dict = {}


def _pairs(k: int):
    if k not in _PAIRS:
        _PAIRS[k] = np.triu_indices(k, 1)
    return _PAIRS[k]


try:  # scipy's compiled scatter-adds (release the GIL; exact for repeated indices)
    from scipy.sparse import _sparsetools as _st

    _st.coo_todense, _st.csc_matvecs  # noqa: B018 (present in this scipy?)
except (ImportError, AttributeError):  # pragma: no cover - other scipy layouts
    _st = None


def _self_check() -> bool:
    """These are scipy internals: check their signatures and results once on a tiny
    case against numpy, and fall back to numpy if anything differs."""
    try:
        n, m = 3, 4
        i = np.array([0, 2, 2, 1], dtype=np.int32)
        j = np.array([1, 1, 1, 0], dtype=np.int32)
        v = np.array([1.0, 2.0, 3.0, 4.0])
        S = np.zeros(n * n)
        _st.coo_todense(n, n, m, i, j, v, S, 0)
        ref = np.zeros(n * n)
        np.add.at(ref, i * n + j, v)
        ok = np.array_equal(S, ref)
        r = np.zeros((n, 3))
        x = np.arange(12.0).reshape(m, 3)
        _st.csc_matvecs(n, m, 3, np.arange(m + 1, dtype=np.int32), i, v, x.reshape(-1), r.reshape(-1))
        ref_r = np.zeros((n, 3))
        np.add.at(ref_r, i, v[:, None] * x)
        return bool(ok and np.allclose(r, ref_r, rtol=0, atol=0))
    except Exception:  # pragma: no cover - other scipy versions
        return False


if _st is not None and not _self_check():  # pragma: no cover
    _st = None

_ARANGE: dict = {}


def _col_ptr(m: int, dtype) -> np.ndarray:
    """``arange(m + 1)``: column pointers of one tap per sample (cached)."""
    key = (m, np.dtype(dtype).char)
    a = _ARANGE.get(key)
    if a is None:
        if len(_ARANGE) > 8:
            _ARANGE.clear()
        a = _ARANGE[key] = np.arange(m + 1, dtype=dtype)
    return a


def _index_dtype(n: int):
    return np.int32 if n * n < 2 ** 31 else np.int64


def _pair_scatter(S: np.ndarray, ii: np.ndarray, w: np.ndarray, wc: np.ndarray) -> None:
    """``S[ii[a], ii[b]] += wc[a] * w[b]`` for the tap pairs a < b of a chunk: compiled
    scatter-adds pair by pair, in sample order (the order ``np.add.at`` adds them in),
    from a product buffer that stays in cache."""
    n = S.shape[0]
    k, m = ii.shape
    Sf = S.reshape(-1)
    buf = np.empty(m)
    for a in range(k - 1):
        wa, ia = wc[a], ii[a]
        for b in range(a + 1, k):
            np.multiply(wa, w[b], out=buf)
            _st.coo_todense(n, n, m, ia, ii[b], buf, Sf, 0)


def _gram_scatter(S: np.ndarray, D: np.ndarray, ii: np.ndarray, w: np.ndarray, wc: np.ndarray,
                  cs: np.ndarray) -> None:
    """The body of :func:`gram_add` on compiled scatter-adds: the pairs (:func:`_pair_scatter`),
    then the squares into ``D`` and the log α column into the last row of ``S``
    (:func:`_vector_scatter` without right-hand sides)."""
    _pair_scatter(S, ii, w, wc)
    _vector_scatter(S, D, None, ii, w, wc, cs, None)


def _vector_scatter(S: np.ndarray, D: np.ndarray, r, ii: np.ndarray, w: np.ndarray,
                    wc: np.ndarray, cs: np.ndarray, cb) -> None:
    r"""Everything of a chunk that is a vector over the unknowns, tap by tap in one
    compiled multi-vector scatter: the log α column of the Gram ``S[n-1] += Σ_s a_s c_s``,
    its diagonal ``D += Σ_s Σ_k c_s w_{sk}^2`` (``wc = w · cs``; rows with ``cs = 0`` reach
    only ``r``) and, unless *r* is None, the right-hand sides ``r (n, 3) += Σ_s a_s cb_s``."""
    n = S.shape[0]
    k, m = ii.shape
    nr = 0 if r is None else 3
    x = np.empty((m, nr + 2))
    if nr:
        x[:, :3] = cb
    x[:, nr] = cs
    acc = np.zeros((n, nr + 2))
    ptr = _col_ptr(m, ii.dtype)
    xf, af = x.reshape(-1), acc.reshape(-1)
    for a in range(k):
        x[:, nr + 1] = wc[a]
        _st.csc_matvecs(n, m, nr + 2, ptr, ii[a], w[a], xf, af)
    if nr:
        r += acc[:, :3]
        r[n - 1] += cb.sum(axis=0)
    S[n - 1] += acc[:, nr]
    D += acc[:, nr + 1]
    D[n - 1] += float(cs.sum())


def _scatter_ok(S: np.ndarray, D: np.ndarray) -> bool:
    return (_st is not None and S.dtype == np.float64 and D.dtype == np.float64
            and S.flags.c_contiguous and D.flags.c_contiguous)


def gram_add(S: np.ndarray, D: np.ndarray, idx: np.ndarray, w: np.ndarray, c: np.ndarray) -> None:
    r"""Accumulate a chunk of rows into the Gram matrix :math:`G = \sum_s c_s a_s a_s^\top`.

    The Gram is kept in two parts so each pair of taps is touched once:
    ``S`` (dense ``(n, n)``, n unknowns) gathers the products of taps ``a < b`` of
    each row and ``D`` (``(n,)``) the squares; then
    :math:`G = S + S^\top + \mathrm{diag}(D)` (see :func:`gram_finish`). Products
    with the log α column (weight 1) are the per-texel data weights and are added
    to the last row of ``S``. Entries are scattered with scipy's compiled
    scatter-add (``coo_todense``; ``np.add.at`` where absent), exact for repeated
    indices (pqp's p read twice, clamped taps).

    Parameters
    ----------
    S : (n, n) float64, D : (n,) float64
        Accumulators, updated in place.
    idx, w : (K, m) arrays
        Taps of the chunk (from :func:`taps`).
    c : (m,) array
        Sample weights (0 drops a row).
    """
    if c.shape != (idx.shape[1],):
        raise ValueError(f"gram_add: c has shape {c.shape}, expected ({idx.shape[1]},)")
    keep = c > 0
    if not keep.all():
        idx, w, c = idx[:, keep], w[:, keep], c[keep]
    if c.shape[0] == 0:
        return
    n = S.shape[0]
    wc = w * c if not np.all(c == 1) else w
    if _scatter_ok(S, D):
        ii = np.ascontiguousarray(idx, dtype=_index_dtype(n))
        _gram_scatter(S, D, ii, np.ascontiguousarray(w, dtype=np.float64),
                      np.ascontiguousarray(wc, dtype=np.float64), np.ascontiguousarray(c, dtype=np.float64))
        return
    k, m = idx.shape
    key_dtype = _index_dtype(n)
    ii = idx.astype(key_dtype, copy=False)
    iin = ii * key_dtype(n)
    npairs = k * (k - 1) // 2
    keys = np.empty((npairs, m), dtype=key_dtype)
    vals = np.empty((npairs, m))
    p = 0
    for a in range(k - 1):  # pairs (a, b > a), written block by block
        nb = k - a - 1
        np.add(iin[a], ii[a + 1:], out=keys[p:p + nb])
        np.multiply(wc[a], w[a + 1:], out=vals[p:p + nb])
        p += nb
    np.add.at(S.reshape(-1), keys.ravel(), vals.ravel())
    D += np.bincount(idx.ravel(), weights=(wc * w).ravel(), minlength=n)
    # log α column: a_s[alpha] = 1
    S[n - 1] += np.bincount(idx.ravel(), weights=wc.ravel(), minlength=n)
    D[n - 1] += c.sum()


def gram_finish(S: np.ndarray, D: np.ndarray) -> np.ndarray:
    r""":math:`G = S + S^\top + \mathrm{diag}(D)`, in place on ``S`` (returned)."""
    n = S.shape[0]
    blk = 128
    for i in range(0, n, blk):  # in cache-sized blocks: no full transposed copy
        for j in range(i, n, blk):
            if i == j:
                t = S[i:i + blk, i:i + blk]
                t += t.T.copy()
            else:
                u = S[i:i + blk, j:j + blk]
                v = S[j:j + blk, i:i + blk]
                s = u + v.T
                u[...] = s
                v[...] = s.T
    S[np.diag_indices_from(S)] += D
    return S


def rhs_add(r: np.ndarray, idx: np.ndarray, w: np.ndarray, cb: np.ndarray) -> None:
    """``r += Σ_s a_s (c_s b_s)`` for a chunk; ``cb`` is ``(m,)`` (one channel)."""
    n = r.shape[0]
    r += np.bincount(idx.ravel(), weights=(w * cb).ravel(), minlength=n)
    r[n - 1] += cb.sum()


def texel_weight(idx: np.ndarray, w: np.ndarray, c: np.ndarray, n_unknowns: int) -> np.ndarray:
    r"""Data weight :math:`\sum_s c_s \sum_{j,k} w_{sjk}` reaching each texel (α last)."""
    out = np.bincount(idx.ravel(), weights=(w * c).ravel(), minlength=n_unknowns)
    out[n_unknowns - 1] += c.sum()
    return out


def observed_unknowns(source, c: np.ndarray | None = None) -> np.ndarray:
    r"""The unknowns that data reach: some sample valid in some channel gives them a
    non-zero tap weight (texels no sample reaches are set by smoothness alone, and
    :func:`brdfactor.factor.fit.build_model` leaves them out of each texture's maximum).

    Parameters
    ----------
    source : NormalEquations or (N, n_unknowns) sparse rows matrix
        The accumulated normal equations (their Gram diagonals: :math:`G_{jj} > 0` or a
        channel correction's :math:`> 0`), or the rows :math:`A` of the samples, with
    c : (N, 3) array
        the per-channel sample weights (only with a rows matrix).

    Returns
    -------
    (n_unknowns,) bool array
    """
    if isinstance(source, NormalEquations):
        seen = np.diag(source.G) > 0
        for corr in source.corr:
            if corr is not None:
                seen |= corr.diagonal() > 0
        return seen
    return (source.T @ (np.asarray(c) > 0).any(axis=1).astype(float)) > 0


@dataclass
class Samples:
    """The data of a fit in log space.

    Attributes
    ----------
    wi, wo : (N, 3) float64
        Direction pairs.
    b : (N, 3) float64
        :math:`\\log f` per channel (0 where masked).
    c : (N, 3) float64
        Per-sample, per-channel weights :math:`c_{s,ch}` (0 where the value is masked).
    group : (N,) int64 or None
        Original sample of each row (rows repeated by isotropic rotations share it);
        cross-validation folds split by group.
    """

    wi: np.ndarray
    wo: np.ndarray
    b: np.ndarray
    c: np.ndarray
    group: np.ndarray | None = None

    def __len__(self) -> int:
        return self.wi.shape[0]

    def subset(self, rows: np.ndarray) -> "Samples":
        rows = np.asarray(rows)
        if rows.dtype == bool:
            take = lambda a: a[rows]  # noqa: E731
        else:
            take = lambda a: np.take(a, rows, axis=0)  # noqa: E731 (row gathers: faster than a[rows])
        g = None if self.group is None else take(self.group)
        return Samples(take(self.wi), take(self.wo), take(self.b), take(self.c), g)

    @property
    def weight_total(self) -> np.ndarray:
        """Total data weight per channel, ``(3,)``."""
        return np.einsum("ij->j", self.c)  # 3× faster than sum(axis=0) over a 3-wide axis


@dataclass
class NormalEquations:
    r"""Data part of the normal equations of one problem.

    ``G`` is the Gram matrix of the samples valid in *all* channels (shared by the
    three solves); ``corr[ch]`` the sparse Gram of the samples valid in channel *ch*
    but not in every channel (None when there are none), so channel *ch* solves
    :math:`(G + \mathrm{corr}_{ch} + R^\top R)\,x = r_{ch}`.
    """

    G: np.ndarray
    corr: list
    r: np.ndarray
    weight: np.ndarray
    n_samples: int

    def gram(self, ch: int):
        return self.G if self.corr[ch] is None else self.G + self.corr[ch].toarray()

    def __add__(self, other: NormalEquations) -> NormalEquations:
        """The normal equations of the union of two disjoint row sets (sums of their Grams,
        corrections, right-hand sides and weights): a fit and its held-out refit share
        one pass over the data (:func:`brdfactor.factor.cv.holdout_split`)."""
        return self.plus(other, 1.0)

    def __sub__(self, other: NormalEquations) -> NormalEquations:
        """The normal equations of this row set without the rows of *other* (a subset of
        them): a held-out refit's system is the fit's less its fold's."""
        return self.plus(other, -1.0)

    def plus(self, other: NormalEquations, s: float) -> NormalEquations:
        """This system plus *s* × *other* (every weight of *other*'s rows scaled by *s*),
        in one copy; its rows are added (s > 0) or taken out (s < 0) of the count."""
        s = float(s)

        def axpy(a, b):  # a + s b without a scaled temporary for s = ±1 (a Gram is large)
            return a + b if s == 1 else a - b if s == -1 else a + s * b

        corr = [a if b is None else (b * s).tocsr() if a is None else axpy(a, b).tocsr()
                for a, b in zip(self.corr, other.corr)]
        return NormalEquations(axpy(self.G, other.G), corr, axpy(self.r, other.r), axpy(self.weight, other.weight),
                               self.n_samples + (other.n_samples if s > 0 else -other.n_samples))


#: largest extra Gram copy (bytes) that a second accumulation thread may hold
_THREAD_GRAM_BYTES = 128 << 20


def _accumulation_threads(n: int, n_chunks: int, grams: int = 1) -> int:
    """Threads for the streaming pass: one per core (at most 2 here), but only while the
    *grams* private Grams per thread stay small (so 64² pqp, a 537 MB Gram, keeps one)."""
    if grams * n * n * 8 > _THREAD_GRAM_BYTES or n_chunks < 2:
        return 1
    return max(1, min(cores(), 4, n_chunks))


def _row_classes(data: Samples):
    """How each row enters the normal equations: ``(c_shared, partial, used)``.

    ``c_shared`` (N,) is the weight of the rows that go into the Gram shared by the three
    channels (0 for the others), ``partial`` (N,) bool marks the rows that go into the
    per-channel corrections, ``used`` the rows valid in some channel (None: all).
    """
    # per-row facts from the (N, 3) weights, column by column (row reductions over a
    # 3-wide axis are slow)
    cols = [data.c[:, ch] for ch in range(data.c.shape[1])]
    v = [col > 0 for col in cols]
    all_valid = np.logical_and.reduce(v)
    any_valid = np.logical_or.reduce(v)
    everywhere = bool(all_valid.all())
    partial = any_valid & ~all_valid
    # channels normally differ only through the mask; if their weights differ
    # otherwise, nothing is shared and every row goes to the per-channel corrections
    eq = np.logical_and.reduce([cols[0] == col for col in cols[1:]]) if len(cols) > 1 else all_valid
    same = bool(np.all(eq)) if everywhere else bool(np.all(eq | ~all_valid))
    if not same:
        partial = any_valid
        c_shared = np.zeros(len(data))
    elif everywhere:
        c_shared = np.ascontiguousarray(cols[0])
    else:
        c_shared = np.where(all_valid, cols[0], 0.0)
    # rows with no valid channel (e.g. below-horizon cells of a MERL grid) add nothing
    used = None if everywhere or any_valid.all() else np.flatnonzero(any_valid)
    return c_shared, partial, used


def _scatter_chunk(acc, n, idx, w, cb, cs, fused, all_shared, unit) -> None:
    """Add one chunk's rows (taps ``idx``/``w``, ``cb = c·b``, shared weights ``cs``) into
    the accumulators ``acc = (S, D, r)``."""
    S_, D_, r_ = acc
    if not fused:
        gram_add(S_, D_, idx, w, cs)
        for ch in range(3):
            rhs_add(r_[:, ch], idx, w, cb[:, ch])
        return
    ii = idx.astype(_index_dtype(n))
    wc = w if unit else w * cs
    if all_shared:  # every row shared: no row to drop
        _pair_scatter(S_, ii, w, wc)
    else:
        keep = cs > 0
        if keep.any():
            _pair_scatter(S_, np.ascontiguousarray(ii[:, keep]), w[:, keep], wc[:, keep])
    _vector_scatter(S_, D_, r_, ii, w, wc, cs, cb)


def _accumulate_chunks(problem, data, c_shared, used, chunk, parts, progress, fold=None):
    """Add the shared Gram (S, D) and right-hand sides r of the used rows into
    ``parts[k] = (S, D, r)``, the chunks shared out between ``len(parts)`` threads. With
    *fold* ((N,) bool), ``parts[k] = ((S, D, r) of all rows, (S, D, r) of the fold's)``:
    each chunk's taps are computed once, the whole chunk scattered into the first and its
    fold columns into the second."""
    n = problem.n_unknowns
    n_threads = len(parts)
    starts = list(range(0, len(data) if used is None else used.size, chunk))
    fused = _st is not None
    # chunk-wide facts, checked once: every used row shared (no row to drop per chunk),
    # unit weights (no product with c)
    cs_used = c_shared if used is None else c_shared[used]
    all_shared = bool(np.all(cs_used > 0))
    unit = bool(np.all(cs_used == 1))
    del cs_used

    def work(k):
        for s in starts[k::n_threads]:
            sl = slice(s, s + chunk) if used is None else used[s:s + chunk]
            idx, w = taps(problem, data.wi[sl], data.wo[sl])
            cb = data.c[sl] * data.b[sl]
            cs = c_shared[sl]
            _scatter_chunk(parts[k] if fold is None else parts[k][0], n, idx, w, cb, cs, fused, all_shared, unit)
            f = None if fold is None else fold[sl]
            if f is not None and f.any():
                _scatter_chunk(parts[k][1], n, np.ascontiguousarray(idx[:, f]), np.ascontiguousarray(w[:, f]),
                               cb[f], cs[f], fused, all_shared, unit)
            if progress is not None:
                progress.update(idx.shape[1])

    if n_threads == 1:
        work(0)
    else:
        # numpy's scatter-adds release the GIL: chunks are shared out between threads,
        # each with its own accumulators, summed at the end (measured 1.7× on 2 cores)
        with ThreadPoolExecutor(n_threads) as ex:
            list(ex.map(work, range(n_threads)))


def _corrections(problem, data, partial) -> list:
    """Sparse per-channel Grams of the rows valid in some channels only (None: none)."""
    corr = [None, None, None]
    rows = np.flatnonzero(partial)
    if rows.size:
        idx, w = taps(problem, data.wi[rows], data.wo[rows])
        A = rows_matrix(idx, w, problem.n_unknowns)
        for ch in range(3):
            cc = data.c[rows, ch]
            if np.any(cc > 0):
                corr[ch] = (A.T @ A.multiply(cc[:, None]).tocsr()).tocsr()
    return corr


def _zeros(n: int):
    return np.zeros((n, n)), np.zeros(n), np.zeros((n, 3))


def _sum_parts(parts):
    """The accumulators of the first thread, with the others' added in."""
    S, D, r = parts[0]
    for S_, D_, r_ in parts[1:]:
        S += S_
        D += D_
        r += r_
    return S, D, r


def normal_equations(problem: Problem, data: Samples, *, chunk: int = CHUNK, progress=None,
                     rows: np.ndarray | None = None, fold: np.ndarray | None = None):
    """Accumulate :class:`NormalEquations` in one streaming pass over *data*.

    Memory: the dense ``(n, n)`` Gram (n unknowns) plus one chunk of taps, whatever
    the number of samples (one Gram and one chunk per thread when the Gram is small
    enough to be accumulated on several cores); the rows valid in some channels only are gathered at once
    into sparse per-channel corrections (memory ∝ their number: meant for the few
    masked values of real data). *progress* is an optional tqdm bar advanced by samples.
    *rows*: an (N,) bool mask, the rows to accumulate (all by default; a mask saves
    copying a subset of the data). *fold*: an (N,) bool mask; then the same pass returns
    ``(equations of all rows, equations of the fold)`` (a fit's and its held-out fold's,
    :func:`brdfactor.factor.cv.holdout_split`).
    """
    if rows is not None and fold is not None:
        raise ValueError("normal_equations: give rows or fold, not both")
    n = problem.n_unknowns
    c_shared, partial, used = _row_classes(data)
    weight, n_rows = data.weight_total, len(data)
    if rows is not None:
        rows = np.asarray(rows, dtype=bool)
        partial = partial & rows
        if used is not None:  # and valid in some channel
            keep = np.zeros(len(data), dtype=bool)
            keep[used] = True
            rows = rows & keep
        used = np.flatnonzero(rows)
        weight, n_rows = data.c[rows].sum(axis=0), int(np.count_nonzero(rows))
    if progress is not None and used is not None:
        progress.update(len(data) - used.size)
    n_chunks = len(range(0, len(data) if used is None else used.size, chunk))
    n_threads = _accumulation_threads(n, n_chunks, 1 if fold is None else 2)
    if fold is None:
        parts = [_zeros(n) for _ in range(n_threads)]
        _accumulate_chunks(problem, data, c_shared, used, chunk, parts, progress)
        S, D, r = _sum_parts(parts)
        del parts
        return NormalEquations(gram_finish(S, D), _corrections(problem, data, partial), r, weight, n_rows)
    fold = np.asarray(fold, dtype=bool)
    parts = [(_zeros(n), _zeros(n)) for _ in range(n_threads)]
    _accumulate_chunks(problem, data, c_shared, used, chunk, parts, progress, fold)
    S, D, r = _sum_parts([p[0] for p in parts])
    whole = NormalEquations(gram_finish(S, D), _corrections(problem, data, partial), r, weight, n_rows)
    S, D, r = _sum_parts([p[1] for p in parts])
    del parts
    part = NormalEquations(gram_finish(S, D), _corrections(problem, data, partial & fold), r,
                           data.c[fold].sum(axis=0),
                           # rows valid in no channel are not counted (as with rows=)
                           int(np.count_nonzero(fold if used is None else fold[used])))
    return whole, part
