"""Sampling of hemisphere directions and of (wi, wo) pairs.

All samplers take a ``numpy.random.Generator`` (or a seed) so results are
reproducible; the same seed gives the same bytes.
"""
from __future__ import annotations

import numpy as np

from ..errors import unknown_choice
from .rusinkiewicz import from_rusinkiewicz
from .spherical import from_spherical, half_vector


def _rng(seed):
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def sample_uniform_hemisphere(n: int, seed=0) -> np.ndarray:
    """n directions uniform in solid angle on z > 0 (pdf 1/2π). Returns (n, 3)."""
    u = _rng(seed).random((n, 2))
    z = 1.0 - u[:, 0]  # in (0, 1]
    return from_spherical(np.arccos(z), 2 * np.pi * u[:, 1])


def sample_cosine_hemisphere(n: int, seed=0) -> np.ndarray:
    """n directions with pdf cosθ/π (Malley's method). Returns (n, 3)."""
    u = _rng(seed).random((n, 2))
    r = np.sqrt(u[:, 0])
    phi = 2 * np.pi * u[:, 1]
    z = np.sqrt(np.maximum(1.0 - u[:, 0], 0.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def sample_stratified_hemisphere(n_theta: int, n_phi: int, seed=0, *, jitter: bool = True) -> np.ndarray:
    """Stratified uniform-solid-angle samples: an n_theta × n_phi grid in (cosθ, φ),
    jittered within each cell. Returns (n_theta·n_phi, 3)."""
    rng = _rng(seed)
    i, j = np.meshgrid(np.arange(n_theta), np.arange(n_phi), indexing="ij")
    if jitter:
        a, b = rng.random(i.shape), rng.random(i.shape)
    else:
        a = b = np.full(i.shape, 0.5)
    z = 1.0 - (i + a) / n_theta
    phi = 2 * np.pi * (j + b) / n_phi
    return from_spherical(np.arccos(z), phi).reshape(-1, 3)


#: the distributions of :func:`sample_pairs`
PAIR_METHODS = ("uniform", "cosine", "stratified", "mixed")
#: share of the pairs of ``sample_pairs(n, "mixed")`` drawn about the specular direction (RGL
#: chm_orange / Neural-BRDF gold-paint fits, held-out log RMSE on uniform pairs: 0.460 / 0.018 with
#: uniform pairs, 0.468 / 0.019 at 0.15, 0.496 / 0.025 at 0.5; model peak over source peak 471 / 0.84,
#: 0.78 / 0.95, 0.82 / 0.94)
HALF_SHARE = 0.15


def _half_batch(m: int, rng):
    """*m* candidate pairs of :func:`sample_half_pairs` (some below the horizon)."""
    u = rng.random((m, 3))
    theta_h = 0.5 * np.pi * u[:, 0] ** 2
    phi_h = 2 * np.pi * u[:, 1]
    theta_d = np.arccos(1.0 - u[:, 2])  # d uniform in solid angle about h
    phi_d = 2 * np.pi * rng.random(m)
    return from_rusinkiewicz(theta_h, phi_h, theta_d, phi_d)


def sample_half_pairs(n: int, seed=0):
    r"""n (wi, wo) pairs concentrated about the specular direction.

    The half vector has :math:`\theta_h = \tfrac{\pi}{2} u^2` (u uniform: the
    :math:`\sqrt{\theta_h}` spacing of MERL's bins, so a highlight a few degrees wide
    gets as many pairs as the rest), :math:`\phi_h` uniform, and the difference vector d
    is uniform in solid angle on the hemisphere about h; pairs with either direction
    below the horizon are rejected and redrawn. Their density is
    :func:`half_pair_density`.

    Returns
    -------
    wi, wo : (n, 3) arrays
    accept : float
        The fraction of candidates above the horizon (the density's normalisation).
    """
    rng = _rng(seed)
    wi_all, wo_all, drawn, kept = [], [], 0, 0
    while kept < n:
        m = max(1024, int(1.5 * (n - kept)) + 64)
        wi, wo = _half_batch(m, rng)
        ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
        wi_all.append(wi[ok])
        wo_all.append(wo[ok])
        drawn += m
        kept += int(ok.sum())
    wi, wo = np.concatenate(wi_all)[:n], np.concatenate(wo_all)[:n]
    return wi, wo, kept / drawn


def half_pair_density(wi: np.ndarray, wo: np.ndarray, accept: float) -> np.ndarray:
    r"""Density of :func:`sample_half_pairs` in :math:`d\omega_i\,d\omega_o`, ``(N,)``.

    With :math:`d\omega_i\,d\omega_o = 4\cos\theta_d\,d\omega_h\,d\omega_d`
    (the reflection Jacobian :math:`d\omega_o = 4 (h\cdot\omega_i)\, d\omega_h` at
    fixed :math:`\omega_i`, and :math:`d = R_h^{-1}\omega_i` a rotation),

    .. math:: p(\omega_i, \omega_o) = \frac{p_h(\omega_h)\, p_d(\omega_d)}
              {4 \cos\theta_d \cdot \text{accept}}, \quad
              p_h = \frac{1}{\sqrt{2\pi\theta_h}\; 2\pi \sin\theta_h}, \quad
              p_d = \frac{1}{2\pi}.
    """
    h = half_vector(wi, wo)
    cos_d = np.clip(np.einsum("ij,ij->i", wi, h), 1e-12, 1.0)
    sin_h = np.hypot(h[:, 0], h[:, 1])
    theta_h = np.maximum(np.arctan2(sin_h, h[:, 2]), 1e-12)
    p_h = 1.0 / (np.sqrt(2 * np.pi * theta_h) * 2 * np.pi * np.maximum(sin_h, 1e-12))
    return p_h / (2 * np.pi) / (4 * cos_d * accept)


def sample_mixed_pairs(n: int, seed=0, share: float = HALF_SHARE):
    r"""n pairs: ``1 - share`` of them uniform in solid angle (:func:`sample_pairs`), the
    rest about the specular direction (:func:`sample_half_pairs`), interleaved.

    Uniformly drawn pairs seldom come near a sharp highlight (a lobe 1° wide covers
    ~1e-4 of the pair space), so a fit to them leaves the peak texels to smoothness
    alone; the half-vector share samples it like MERL's √θh bins.

    Returns
    -------
    wi, wo : (n, 3) arrays
    weight : (n,) array
        The solid-angle weight of each pair, ``p_uniform / p_mixture`` (mean ≈ 1): the
        weights that make sums over these pairs estimate integrals over uniform pairs.
    """
    rng = _rng(seed)
    n_half = int(round(share * n))
    wi_u, wo_u = sample_uniform_hemisphere(n - n_half, rng), sample_uniform_hemisphere(n - n_half, rng)
    wi_h, wo_h, accept = sample_half_pairs(n_half, rng)
    order = rng.permutation(n)
    wi = np.concatenate([wi_u, wi_h])[order]
    wo = np.concatenate([wo_u, wo_h])[order]
    p_u = 1.0 / (2 * np.pi) ** 2
    p_mix = (1 - share) * p_u + share * half_pair_density(wi, wo, accept)
    return wi, wo, p_u / p_mix


def sample_pairs(n: int, method: str = "uniform", seed=0):
    """n (wi, wo) pairs of independent hemisphere directions.

    Parameters
    ----------
    method : {"uniform", "cosine", "stratified", "mixed"}
        Distribution of each direction. "stratified" uses a √n × √n grid per
        direction (n rounded to a square), with independent shuffles; "mixed" is
        :func:`sample_mixed_pairs` (its weights dropped).

    Returns
    -------
    wi, wo : (n, 3) arrays
    """
    rng = _rng(seed)
    if method == "uniform":
        return sample_uniform_hemisphere(n, rng), sample_uniform_hemisphere(n, rng)
    if method == "cosine":
        return sample_cosine_hemisphere(n, rng), sample_cosine_hemisphere(n, rng)
    if method == "stratified":
        k = max(1, int(round(np.sqrt(n))))
        nt = max(1, int(round(np.sqrt(k / 4)))) if k >= 4 else 1
        a = sample_stratified_hemisphere(nt, max(1, n // nt), rng)[:n]
        b = sample_stratified_hemisphere(nt, max(1, n // nt), rng)[:n]
        return a[rng.permutation(len(a))], b[rng.permutation(len(b))]
    if method == "mixed":
        return sample_mixed_pairs(n, rng)[:2]
    raise unknown_choice("sampling method", method, list(PAIR_METHODS))


def merl_grid(*, centers: bool = True):
    """The MERL (90 θh × 90 θd × 180 φd) grid as (wi, wo) pairs, φh = 0.

    Bin centres follow the MERL layout: θh = (i+½)²/90² · π/2 (inverse of the
    square-root mapping), θd = (j+½)·π/180, φd = (k+½)·π/180 over [0, π).

    Returns
    -------
    wi, wo : (1_458_000, 3) arrays, in MERL index order
        (index = φd + 180·θd + 180·90·θh).
    theta_h, theta_d, phi_d : (1_458_000,) arrays
    """

    off = 0.5 if centers else 0.0
    i = np.arange(90)
    th = ((i + off) / 90.0) ** 2 * (np.pi / 2)
    td = (np.arange(90) + off) * (np.pi / 2) / 90
    pd = (np.arange(180) + off) * np.pi / 180
    TH, TD, PD = np.meshgrid(th, td, pd, indexing="ij")
    TH, TD, PD = TH.ravel(), TD.ravel(), PD.ravel()
    wi, wo = from_rusinkiewicz(TH, np.zeros_like(TH), TD, PD)
    return wi, wo, TH, TD, PD
