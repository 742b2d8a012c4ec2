r"""Fitting the lobe table of :mod:`.lobes` from a BRDF, by quadrature over ωi.

Per view direction: a quadrature over ωi that resolves sharp lobes (:func:`view_quadrature`),
the lobe density :math:`g_c(\omega_i) = f_c\cos\theta_i` there, its integral :math:`A_c`, the
lobe axis and spreads (:func:`_moments`), then the least-squares
layer and split (:func:`_fit`). The least squares runs on the Gram matrix of the basis
:math:`[K_1, K_{n_0}, \dots, K_{n_{L-1}}]` (upper hemisphere, plus the part of the specular
lobes below the horizon), so each of the ``L x`` :data:`~.lobes.FRACTIONS` candidates costs a
few small dot products.
"""
from __future__ import annotations

import numpy as np

from ...errors import InputError, unknown_choice
from .lobes import (_CHUNK, ANISOTROPY_THRESHOLD, DEFAULT_QUADRATURE, DEFAULT_RES, FLOOR_QUANTILE, FRACTIONS,
                    PLANAR_TOLERANCE, TAP_OFFSETS, ViewTable, _unit, hemisphere_quadrature, plane_of_incidence,
                    view_directions)
from .prefilter import LOBE_EXPONENTS as EXPONENTS

#: the tap spreads tried, in units of the moment-matched sqrt(λ1 - λ2) (the least-squares
#: choice per view direction: the layers' own width and the horizon make the moment match
#: too narrow for most lobes)
SPREAD_FACTORS = (1.0, 1.5, 2.0)
#: the cap of fine quadrature about each view's specular direction (:func:`view_quadrature`):
#: its radius in θh (degrees), rings and azimuthal cells
CAP_RADIUS, CAP_RINGS, CAP_AZIMUTHS = 30.0, 40, 32


def view_quadrature(wo: np.ndarray, n: int):
    r"""Quadrature over ωi for each view direction: ``wi (M, N, 3)``, weights ``w (M, N)``.

    The midpoint rule of :func:`~.lobes.hemisphere_quadrature` (``n²`` points, about
    2.2° apart at n = 64) misses lobes narrower than its spacing: the sharp highlights that
    1-D maps fit (0.3° wide on Neural-BRDF aluminium), whose albedo it then gets wrong
    by tens of percent from one view texel to the next. So the points whose half vector
    :math:`h = \mathrm{normalize}(\omega_i + \omega_o)` lies within :data:`CAP_RADIUS` of the
    normal are replaced by a polar grid *in h* of :data:`CAP_RINGS` rings (edges at
    :math:`\rho (k/K)^2`: finest at the centre) by :data:`CAP_AZIMUTHS` cells, mapped to
    :math:`\omega_i = 2(\omega_o\cdot h)h - \omega_o` with the exact Jacobian
    :math:`d\omega_i = 4(\omega_o\cdot h)\,d\omega_h` (a microfacet lobe is round in h at
    every view angle; in ωi it is a thin sliver at grazing views). Points below the horizon
    get weight 0; the other grid points are scaled (by about 1 ± 10⁻³) so that the weights
    sum to 2π.
    """
    base, d_omega = hemisphere_quadrature(n)
    m = wo.shape[0]
    rho = np.radians(CAP_RADIUS)
    inside = _unit(base[None, :, :] + wo[:, None, :])[..., 2] >= np.cos(rho)   # (M, N0)
    edges = rho * (np.arange(CAP_RINGS + 1) / CAP_RINGS) ** 2
    theta = 0.5 * (edges[:-1] + edges[1:])
    phi = 2 * np.pi * (np.arange(CAP_AZIMUTHS) + 0.5) / CAP_AZIMUTHS
    ring = 2 * np.pi * (np.cos(edges[:-1]) - np.cos(edges[1:])) / CAP_AZIMUTHS
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    h = np.stack([st * np.cos(phi), st * np.sin(phi), ct * np.ones_like(phi)], axis=-1).reshape(-1, 3)
    oh = wo @ h.T                                                            # (M, C)
    cap = 2 * oh[..., None] * h[None, :, :] - wo[:, None, :]
    cap_w = np.where((oh > 0) & (cap[..., 2] > 0), 4 * oh * np.repeat(ring, CAP_AZIMUTHS)[None, :], 0.0)
    scale = (2 * np.pi - cap_w.sum(axis=1)) / (2 * np.pi - d_omega * inside.sum(axis=1))
    wi = np.concatenate([np.broadcast_to(base, (m,) + base.shape), cap], axis=1)
    w = np.concatenate([np.where(inside, 0.0, d_omega * scale[:, None]), cap_w], axis=1)
    return wi, w


def lobe_samples(material, wo: np.ndarray, wi: np.ndarray) -> np.ndarray:
    r"""``g (M, N, 3)``: the lobe density :math:`f(\omega_i, \omega_o)\cos\theta_i` for the view
    directions ``wo (M, 3)`` at their quadrature directions ``wi (M, N, 3)`` (0 below the horizon)."""
    m, n = wi.shape[:2]
    up = wi[..., 2] > 0
    f = np.zeros((m, n, 3))
    pts = np.broadcast_to(wo[:, None, :], wi.shape)
    f[up] = material.eval(wi[up], pts[up], check=False)
    return f * np.maximum(wi[..., 2], 0.0)[..., None]


def _moments(g: np.ndarray, w: np.ndarray, wo: np.ndarray, wi: np.ndarray, n_grid: int):
    """Albedo ``A (M, 3)``, lobe axis ``d (M, 3)``, spreads ``λ1, λ2 (M,)`` and major axis
    ``e1 (M, 3)`` of the part of each lobe above its channels' diffuse floors (the floor: a
    quantile over the first *n_grid* points, the hemisphere grid)."""
    k1 = np.maximum(wi[..., 2], 0.0) / np.pi                                 # (M, N)
    albedo = np.einsum("mnc,mn->mc", g, w)
    norm = np.where(albedo > 0, albedo, 1.0)[:, None, :]
    rel = g / norm
    grid = slice(0, n_grid)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(k1[:, grid, None] > 0, rel[:, grid] / k1[:, grid, None], 0.0)
    floor = np.quantile(ratio, FLOOR_QUANTILE, axis=1)                        # (M, 3)
    excess = np.maximum(rel - floor[:, None, :] * k1[..., None], 0.0).sum(axis=2) * w   # (M, N)
    total = excess.sum(axis=1)
    mirror = wo * np.array([-1.0, -1.0, 1.0])
    d = _unit(np.where((total > 0)[:, None], np.einsum("mn,mni->mi", excess, wi), mirror))
    p = wi - np.einsum("mni,mi->mn", wi, d)[..., None] * d[:, None, :]
    cov = np.einsum("mn,mni,mnj->mij", excess, p, p) / np.where(total > 0, total, 1.0)[:, None, None]
    lam, vec = np.linalg.eigh(cov)                                           # ascending
    return albedo, d, lam[:, 2], lam[:, 1], vec[:, :, 2]


def _tap_directions(d, e1, spread, taps: int) -> np.ndarray:
    """``(M, T, 3)`` unit tap directions along the major axis."""
    u = TAP_OFFSETS[taps]
    return _unit(d[:, None, :] + (u[None, :, None] * spread[:, None, None]) * e1[:, None, :])


def _powers(c: np.ndarray) -> np.ndarray:
    """``max(c, 0)^n`` for every n of :data:`EXPONENTS` (powers of two: repeated squaring),
    stacked on a new axis 1."""
    x = np.maximum(c, 0.0)
    out = [x]
    for _ in range(len(EXPONENTS) - 1):
        x = x * x
        out.append(x)
    return np.stack(out, axis=1)


def _gram(taps_dirs: np.ndarray, wi: np.ndarray, w: np.ndarray, g: np.ndarray):
    """Gram matrix ``(M, L+1, L+1)`` of the basis and its products ``(M, L+1, 3)`` with *g*,
    in the inner product of the quadrature ``(wi (M, N, 3), w (M, N))``; the part of the
    specular lobes below the horizon on the mirrored points."""
    norm = ((EXPONENTS + 1) / (2 * np.pi) / taps_dirs.shape[1])[None, :, None]
    lower = wi * np.array([1.0, 1.0, -1.0])
    up = _powers(np.einsum("mni,mti->mtn", wi, taps_dirs)).sum(axis=2) * norm     # (M, L, N)
    low = _powers(np.einsum("mni,mti->mtn", lower, taps_dirs)).sum(axis=2) * norm
    k1 = (np.maximum(wi[..., 2], 0.0) / np.pi)[:, None, :]
    basis = np.concatenate([k1, up], axis=1)                                  # (M, L+1, N)
    bw = basis * w[:, None, :]
    gram = np.matmul(bw, basis.transpose(0, 2, 1))
    gram[:, 1:, 1:] += np.matmul(low * w[:, None, :], low.transpose(0, 2, 1))
    return gram, np.matmul(bw, g)


def _candidates() -> tuple:
    """Coefficient vectors ``δ (C, L+1)`` of ``K_(ℓ) − K_1`` for every candidate level ℓ."""
    levels, rows = [], []
    top = len(EXPONENTS) - 1
    for lo in range(top + 1):
        for t in (FRACTIONS if lo < top else (0.0,)):
            row = np.zeros(top + 2)
            row[0] = -1.0
            row[1 + lo] += 1.0 - t
            if t:
                row[2 + lo] += t
            levels.append(lo + t)
            rows.append(row)
    return np.array(levels), np.array(rows)


def _fit(gram: np.ndarray, proj: np.ndarray, albedo: np.ndarray):
    """The best candidate per view direction: ``(level (M,), s (M, 3), cost (M,))`` minimising
    :math:`\\sum_c \\|g_c - A_c K_1 - s_c (K_{(\\ell)} - K_1)\\|^2 / A_c^2`, ``0 <= s_c <= A_c``."""
    levels, delta = _candidates()
    den = np.einsum("kp,mpq,kq->mk", delta, gram, delta)                     # (M, C)
    num = np.einsum("kp,mpc->mkc", delta, proj) - albedo[:, None, :] * np.einsum("kp,mp->mk", delta,
                                                                                 gram[:, :, 0])[..., None]
    s = np.clip(num / np.maximum(den, 1e-300)[..., None], 0.0, albedo[:, None, :])
    weight = 1.0 / np.maximum(albedo, 1e-12) ** 2
    cost = ((s * s * den[..., None] - 2 * s * num) * weight[:, None, :]).sum(axis=2)
    best = np.argmin(cost, axis=1)
    rows = np.arange(best.size)
    return levels[best], s[rows, best], cost[rows, best]


def fit_view_table(material, *, res: int = DEFAULT_RES, quadrature: int = DEFAULT_QUADRATURE,
                   taps=1) -> ViewTable:
    """The :class:`~.lobes.ViewTable` of *material* (any BRDF source with ``eval``), ``res``
    view texels per side, a ``quadrature²`` grid of ωi, ``taps`` 1, 4 or ``"auto"``."""
    if not 2 <= int(res) <= 64 or not 8 <= int(quadrature) <= 512:
        raise InputError(f"view table: need 2 <= res <= 64 and 8 <= quadrature <= 512, got {res}, {quadrature}")
    if taps not in ("auto", 1, 4):
        raise unknown_choice("taps", taps, ["auto", 1, 4])
    wo, shrink = view_directions(int(res))
    q = int(quadrature)
    normal = np.array([[0.0, 0.0, 1.0]])
    wi, w = view_quadrature(normal, q)
    _, _, l1, l2, _ = _moments(lobe_samples(material, normal, wi), w, normal, wi, q * q)
    ecc = float((l1[0] - l2[0]) / max(l1[0] + l2[0], 1e-300))
    if taps == "auto":
        taps = 4 if ecc > ANISOTROPY_THRESHOLD else 1
    fields = {k: [] for k in ("albedo", "level", "specular", "direction", "axis", "spread")}
    for s in range(0, wo.shape[0], _CHUNK):
        o = wo[s:s + _CHUNK]
        wi, w = view_quadrature(o, q)
        g = lobe_samples(material, o, wi)
        albedo, d, l1, l2, e1 = _moments(g, w, o, wi, q * q)
        best = None
        for factor in (SPREAD_FACTORS if taps > 1 else (0.0,)):
            spread = factor * np.sqrt(np.maximum(l1 - l2, 0.0))
            fit = _fit(*_gram(_tap_directions(d, e1, spread, taps), wi, w, g), albedo) + (spread,)
            better = np.ones(o.shape[0], bool) if best is None else fit[2] < best[2]
            best = fit if best is None else tuple(np.where(better.reshape((-1,) + (1,) * (np.ndim(a) - 1)), a, b)
                                                  for a, b in zip(fit, best))
        level, spec, _, spread = best
        for k, v in zip(fields, (albedo, level, spec, d, e1, spread)):
            fields[k].append(v)
    r = int(res)
    f = {k: np.concatenate(v).reshape((r, r) + np.shape(v[0])[1:]) for k, v in fields.items()}
    tilt, off = plane_of_incidence(f["direction"].reshape(-1, 3), wo)
    planar = taps == 1 and float(np.max(off[wo[:, 2] < np.cos(np.radians(5.0))], initial=0.0)) \
        <= np.radians(PLANAR_TOLERANCE)
    return ViewTable(albedo=f["albedo"], diffuse=f["albedo"] - f["specular"], specular=f["specular"],
                     level=f["level"], direction=f["direction"], axis=f["axis"], spread=f["spread"],
                     taps=int(taps), shrink=shrink, eccentricity=ecc, planar=bool(planar), tilt=tilt.reshape(r, r))
