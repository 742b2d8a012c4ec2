r"""Fitting an additive diffuse term and sums of products: Levenberg–Marquardt in log space.

The model :math:`\hat f = k_d + \sum_k P_k`, :math:`P_k = \exp(a_{k,s}^\top x_k)` (term *k*'s
homomorphic row :math:`a_{k,s}`, :mod:`brdfactor.factor.system`, with its log α), is not
linear in the log texels, so it is fitted on the same objective as the homomorphic fit,

.. math:: E = \sum_s c_s \big(\log \hat f_s - \log f_s\big)^2 + \sum_k \|R_k x_k\|^2 ,

by Levenberg–Marquardt per colour channel. With :math:`u_{k,s} = P_{k,s}/\hat f_s` the
Jacobian row of sample *s* is :math:`(u_{1,s} a_{1,s}, \dots, u_{K,s} a_{K,s},\ 1/\hat f_s)`:
the sparsity of the homomorphic rows (each term's taps scaled by its share of the value)
plus one column for :math:`k_d`. Its Gram :math:`J^\top C J` is accumulated with the same
compiled scatter as the linear system (:func:`~brdfactor.factor.system.gram_add`, the
implicit last column being a dummy unknown that is dropped) and each step solves
:math:`(J^\top C J + R^\top R + \mu\,\mathrm{diag})\,\delta = -\nabla E`; :math:`k_d` is kept
:math:`\ge 0` by projection, a step is accepted only if it lowers *E* (so the fit is never
worse than where it starts: the single product, :math:`k_d = 0`, is a feasible start).
Every iterate is also projected into what the 8-bit storage holds: each texture channel's
log texels at most :data:`FIT_SPAN` below its maximum (``log8`` floors the rest), so the
fitted model and its 8-bit storage agree.

Starting point (:func:`initial_terms`): term 1 is the homomorphic solution of its layout on
:math:`\log (f - k_{d,0})`; each later term is the homomorphic fit of what the earlier ones
leave, :math:`\log\max(f - 0.7\sum_{l<k} P_l,\ 0.05 f)`, the earlier terms scaled by 0.7 —
a broad lobe first, then a sharper one. The steps run on a seeded subset of at most
:data:`LM_ROWS` rows (the linear solves use every row).

This goes beyond McCool et al. 2001 (one product, no additive term); sums of products
of this kind are the "multiple-term" factorizations of Kautz & McCool 1999 and Lawrence
et al. 2004, here fitted in log space so every term stays positive.
"""
from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg as sl

from .._threads import blas_threads
from .solvers.fast import DENSE64_MAX
from .system import gram_add, gram_finish, taps
from .texture import LOG8_MAX_SPAN

#: rows of the Levenberg–Marquardt steps (a seeded subset of the fit rows above it)
LM_ROWS = 120_000
#: rows per accumulation chunk
LM_CHUNK = 1 << 14
#: initial damping μ (relative to the Gram's diagonal) and its factors
MU0, MU_DOWN, MU_UP = 1e-3, 1 / 3, 4.0
#: stop when a step lowers E by less than this fraction
REL_TOL = 1e-5
#: largest log range (nats) of a texture channel in the steps: the ``log8`` storage's
#: :data:`~brdfactor.factor.texture.LOG8_MAX_SPAN` less a margin. A term may otherwise use
#: a texture spanning e^36 under an α of 1e18, whose floored 8-bit texels (stored at most
#: e^27.6 below the maximum) are then e^8 too bright (an RGL malachite fit: 8-bit log RMSE
#: 5.0 against 0.63 unquantised)
FIT_SPAN = LOG8_MAX_SPAN - 0.5
#: the scale of the earlier terms and the floor of the residual target when a term is added
RESIDUAL_SCALE, RESIDUAL_FLOOR = 0.7, 0.05


@dataclass
class SumFitResult:
    """What :func:`fit_sum` returns.

    Attributes
    ----------
    X : list of (n_k, 3) arrays
        Each term's unknowns (log texels, then log α), per channel.
    kd : (3,) array
    objective : list of lists
        *E* per accepted step, per channel (the first entry: the starting point).
    steps : list of int
        Accepted steps per channel.
    rows : int
        Rows the steps ran on.
    time_s : float
    """

    X: list
    kd: np.ndarray
    objective: list = field(default_factory=list)
    steps: list = field(default_factory=list)
    rows: int = 0
    time_s: float = 0.0

    def to_dict(self) -> dict:
        return {"objective": [[float(o) for o in ob] for ob in self.objective], "steps": list(self.steps),
                "rows": int(self.rows), "time_s": float(self.time_s), "kd": self.kd.tolist()}


def _merged_taps(problem, wi, wo):
    """:func:`~brdfactor.factor.system.taps` with the two taps of each column of a one-row
    (polar) texture merged: the same row, half the taps (a quarter of the Gram's pairs)."""
    idx, w = taps(problem, wi, wo)
    keep_i, keep_w = [], []
    for j, (_, t) in enumerate(problem.layout.factors):
        i4, w4 = idx[4 * j:4 * j + 4], w[4 * j:4 * j + 4]
        if problem.sizes[t][0] == 1:  # rows r0 == r1: taps 0/2 and 1/3 are the same texels
            keep_i.append(i4[:2])
            keep_w.append(w4[:2] + w4[2:])
        else:
            keep_i.append(i4)
            keep_w.append(w4)
    return np.concatenate(keep_i), np.concatenate(keep_w)


class _Taps:
    """The rows of every term on a fixed set of samples: ``idx``/``w`` (tap-major) per term,
    global unknown offsets, and the kd column."""

    def __init__(self, problems, wi, wo):
        self.parts = [_merged_taps(p, wi, wo) for p in problems]
        sizes = [p.n_unknowns for p in problems]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.kd_col = int(self.offsets[-1])
        self.n = self.kd_col + 1
        # the log texels of each texture of each term (log α excluded), for project()
        self.segments = [(int(o + a), int(o + b)) for o, p in zip(self.offsets, problems)
                         for a, b in zip(p.offsets[:-1], p.offsets[1:])]

    def project(self, x):
        """*x* with every texture's log texels raised to at least its maximum minus
        :data:`FIT_SPAN` (in place; returns *x*): the models the ``log8`` storage holds."""
        for a, b in self.segments:
            seg = x[a:b]
            np.maximum(seg, seg.max() - FIT_SPAN, out=seg)
        return x

    def split(self, x):
        return [x[self.offsets[k]:self.offsets[k + 1]] for k in range(len(self.parts))]

    def log_terms(self, xs, rows):
        """:math:`a_{k,s}^\\top x_k` per term at *rows* (a slice), ``(K, m)``."""
        out = []
        for (idx, w), x in zip(self.parts, xs):
            i, ww = idx[:, rows], w[:, rows]
            out.append(np.einsum("tm,tm->m", ww, x[i]) + x[-1])
        return np.array(out)


def _objective(tp, xs, kd, b, c, regs):
    g = tp.log_terms(xs, slice(None))
    tot = kd + np.exp(g).sum(axis=0)
    r = np.log(tot) - b
    return float(np.sum(c * r * r) + sum(x @ reg.matvec(x) for x, reg in zip(xs, regs)))


def _normal_equations(tp, xs, kd, b, c, regs):
    """Gram ``J^T C J + R^T R`` and gradient ``J^T C r + R^T R x`` at (xs, kd)."""
    n = tp.n
    S, D = np.zeros((n + 1, n + 1)), np.zeros(n + 1)
    grad = np.zeros(n)
    m = len(b)
    for s in range(0, m, LM_CHUNK):
        rows = slice(s, min(m, s + LM_CHUNK))
        P = np.exp(tp.log_terms(xs, rows))
        tot = kd + P.sum(axis=0)
        u = P / tot
        cr = c[rows] * (np.log(tot) - b[rows])
        idx, w = [], []
        for k, (ik, wk) in enumerate(tp.parts):
            off = tp.offsets[k]
            idx += [ik[:, rows] + off, np.full((1, u.shape[1]), tp.offsets[k + 1] - 1)]
            w += [wk[:, rows] * u[k], u[k][None, :]]
        idx.append(np.full((1, u.shape[1]), tp.kd_col))
        w.append((1.0 / tot)[None, :])
        idx, w = np.concatenate(idx), np.concatenate(w)
        gram_add(S, D, idx, w, c[rows])
        grad += np.bincount(idx.ravel(), weights=(w * cr).ravel(), minlength=n)
    G = gram_finish(S, D)[:n, :n].copy()  # the last unknown was gram_add's implicit column
    for k, (x, reg) in enumerate(zip(xs, regs)):
        o0, o1 = tp.offsets[k], tp.offsets[k + 1]
        block = np.zeros((o1 - o0, o1 - o0))
        reg.add_to_dense(block)
        G[o0:o1, o0:o1] += block
        grad[o0:o1] += reg.matvec(x)
    return G, grad


def _lm_channel(tp, x0, kd0, b, c, regs, steps, use_kd):
    """Levenberg–Marquardt on one channel from ``(x0, kd0)``: ``(x, kd, objectives, accepted)``;
    every iterate projected into the 8-bit storage's log range (:meth:`_Taps.project`)."""
    x, kd, mu = tp.project(x0.copy()), float(kd0), MU0
    E = _objective(tp, tp.split(x), kd, b, c, regs)
    hist, accepted = [E], 0
    for _ in range(int(steps)):
        G, grad = _normal_equations(tp, tp.split(x), kd, b, c, regs)
        if not use_kd:  # kd stays 0: its row and column out of the step
            G[tp.kd_col, :] = G[:, tp.kd_col] = 0.0
            G[tp.kd_col, tp.kd_col], grad[tp.kd_col] = 1.0, 0.0
        diag = np.maximum(np.diag(G), 1e-12 * max(np.max(np.diag(G)), 1e-300))
        for _ in range(8):
            A = G + mu * np.diag(diag)
            try:
                with blas_threads(1) if len(A) <= DENSE64_MAX else contextlib.nullcontext():
                    delta = -sl.cho_solve(sl.cho_factor(A, check_finite=False), grad, check_finite=False)
            except (sl.LinAlgError, ValueError):
                mu *= MU_UP
                continue
            xn = tp.project(x + delta)
            kdn = max(kd + float(delta[tp.kd_col]), 0.0) if use_kd else 0.0
            xn[tp.kd_col] = 0.0
            En = _objective(tp, tp.split(xn), kdn, b, c, regs)
            if np.isfinite(En) and En < E:
                break
            mu *= MU_UP
        else:
            break
        done = E - En <= REL_TOL * E
        x, kd, E, mu, accepted = xn, kdn, En, max(mu * MU_DOWN, 1e-9), accepted + 1
        hist.append(E)
        if done:
            break
    return x, kd, hist, accepted


def fit_sum(problems, samples, regs, X0, kd0, *, steps: int = 25, use_kd: bool = True,
            seed: int = 0, progress=None) -> SumFitResult:
    r"""Levenberg–Marquardt refinement of :math:`k_d + \sum_k P_k` (module docstring).

    Parameters
    ----------
    problems : list of Problem
        One single-product problem per term.
    samples : Samples
        The fit rows (log values ``b``, weights ``c``).
    regs : list of Regulariser
        The smoothness of each term's problem (at the fit's λ).
    X0 : list of (n_k, 3) arrays
        Starting unknowns per term (:func:`initial_terms`).
    kd0 : (3,) array
        Starting kd (ignored when ``use_kd`` is False: kd stays 0).
    steps : int
        Most accepted steps per channel.
    seed : int
        Seeds the row subset (:data:`LM_ROWS`).
    progress : tqdm-like or None
        Updated by 1 after each channel.

    Returns
    -------
    SumFitResult
    """
    t0 = time.perf_counter()
    rows = lm_rows(len(samples), seed)
    sub = samples.subset(rows)
    tp = _Taps(problems, sub.wi, sub.wo)
    X = [np.array(x, dtype=np.float64) for x in X0]
    kd = np.zeros(3) if not use_kd else np.maximum(np.asarray(kd0, dtype=np.float64), 0.0)
    hist, acc = [], []
    for ch in range(3):
        keep = sub.c[:, ch] > 0
        x0 = np.concatenate([x[:, ch] for x in X] + [[0.0]])
        xk, kdk, h, a = _lm_channel(tp, x0, kd[ch], sub.b[keep, ch], sub.c[keep, ch], regs, steps, use_kd) \
            if keep.all() else _lm_subset(tp, problems, sub, keep, x0, kd[ch], ch, regs, steps, use_kd)
        for k, part in enumerate(tp.split(xk)):
            X[k][:, ch] = part
        kd[ch] = kdk
        hist.append(h)
        acc.append(a)
        if progress is not None:
            progress.update(1)
    return SumFitResult(X, kd, hist, acc, len(rows), time.perf_counter() - t0)


def lm_rows(n: int, seed: int) -> np.ndarray:
    """The rows the steps run on: all *n*, or a seeded sorted subset of :data:`LM_ROWS`."""
    if n <= LM_ROWS:
        return np.arange(n)
    return np.sort(np.random.default_rng([int(seed), 11]).choice(n, LM_ROWS, False))


def objective(problems, samples, X, kd, regs, seed: int = 0) -> float:
    """*E* of the module docstring, summed over channels, on the rows of :func:`lm_rows`."""
    sub = samples.subset(lm_rows(len(samples), seed))
    tp = _Taps(problems, sub.wi, sub.wo)
    total = 0.0
    for ch in range(3):
        keep = sub.c[:, ch] > 0
        xs = [np.asarray(x)[:, ch] for x in X]
        g = tp.log_terms(xs, slice(None))[:, keep]
        r = np.log(kd[ch] + np.exp(g).sum(axis=0)) - sub.b[keep, ch]
        total += float(np.sum(sub.c[keep, ch] * r * r) + sum(x @ reg.matvec(x) for x, reg in zip(xs, regs)))
    return total


def _lm_subset(tp, problems, sub, keep, x0, kd0, ch, regs, steps, use_kd):
    """:func:`_lm_channel` on the rows valid in channel *ch* (masked values carry no weight)."""
    part = sub.subset(np.flatnonzero(keep))
    tpc = _Taps(problems, part.wi, part.wo)
    return _lm_channel(tpc, x0, kd0, part.b[:, ch], part.c[:, ch], regs, steps, use_kd)


def initial_terms(problems, samples, solve_linear, kd0=None):
    """The starting point of :func:`fit_sum` (module docstring).

    Parameters
    ----------
    problems : list of Problem
    samples : Samples
    solve_linear : callable ``(problem, samples) -> X (n, 3)``
        The homomorphic solve of one product (the fit's solver at its λ).
    kd0 : (3,) array or None
        Subtracted from the data before term 1 is fitted.

    Returns
    -------
    list of (n_k, 3) arrays
    """
    f = np.exp(samples.b)
    base = f - (0.0 if kd0 is None else np.asarray(kd0))
    target = np.log(np.maximum(base, RESIDUAL_FLOOR * f))
    X, total = [], np.zeros_like(f)
    for k, prob in enumerate(problems):
        x = solve_linear(prob, replace(samples, b=np.where(samples.c > 0, target, 0.0)))
        X.append(np.array(x, dtype=np.float64))
        if k + 1 == len(problems):
            break
        for xp in X:  # the earlier terms shrink to make room for the next
            xp[-1] += np.log(RESIDUAL_SCALE)
        tp = _Taps(problems[:k + 1], samples.wi, samples.wo)
        total = np.stack([np.exp(tp.log_terms([xx[:, ch] for xx in X], slice(None))).sum(axis=0)
                          for ch in range(3)], axis=1)
        target = np.log(np.maximum(base - total, RESIDUAL_FLOOR * f))
    return X
