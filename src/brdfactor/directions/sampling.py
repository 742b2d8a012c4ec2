"""Sampling of hemisphere directions and of (wi, wo) pairs.

All samplers take a ``numpy.random.Generator`` (or a seed) so results are
reproducible; the same seed gives the same bytes.
"""
from __future__ import annotations

import numpy as np

from ..errors import unknown_choice
from .rusinkiewicz import from_rusinkiewicz
from .spherical import from_spherical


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


def sample_pairs(n: int, method: str = "uniform", seed=0):
    """n (wi, wo) pairs of independent hemisphere directions.

    Parameters
    ----------
    method : {"uniform", "cosine", "stratified"}
        Distribution of each direction. "stratified" uses a √n × √n grid per
        direction (n rounded to a square), with independent shuffles.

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
    raise unknown_choice("sampling method", method, ["uniform", "cosine", "stratified"])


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
