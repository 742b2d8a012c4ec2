"""Spherical coordinates in the local frame (z the normal)."""
from __future__ import annotations

import numpy as np


def normalize(v: np.ndarray) -> np.ndarray:
    """Normalise rows of ``v`` (N, 3); zero rows stay zero."""
    v = np.asarray(v, dtype=np.float64)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    n = np.sqrt(x * x + y * y + z * z)[..., None]  # np.linalg.norm's sum, bit for bit, 2x faster
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def half_vector(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """h = normalize(wi + wo), ``(N, 3)``."""
    return normalize(np.asarray(wi, dtype=np.float64) + np.asarray(wo, dtype=np.float64))


def to_spherical(w: np.ndarray):
    """(N, 3) unit vectors -> (theta, phi): theta from the normal, phi in (-pi, pi]."""
    w = np.asarray(w, dtype=np.float64)
    theta = np.arctan2(np.hypot(w[..., 0], w[..., 1]), w[..., 2])  # accurate near the poles
    phi = np.arctan2(w[..., 1], w[..., 0])
    return theta, phi


def from_spherical(theta, phi) -> np.ndarray:
    """(theta, phi) -> (N, 3) unit vectors (x = sinθ cosφ, y = sinθ sinφ, z = cosθ)."""
    theta = np.asarray(theta, dtype=np.float64)
    phi = np.asarray(phi, dtype=np.float64)
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)
