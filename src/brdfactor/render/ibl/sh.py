r"""Irradiance from nine spherical-harmonic coefficients (Ramamoorthi & Hanrahan 2001).

The environment's radiance is projected on the real spherical harmonics of bands 0–2
(:func:`basis`, world axes), :math:`L_{lm} = \sum_{texels} L(\omega)\,Y_{lm}(\omega)\,\Delta\Omega`,
and the irradiance of a surface with normal :math:`n` is

.. math:: E(n) = \sum_{l \le 2,\,m} \hat A_l\, L_{lm}\, Y_{lm}(n), \qquad
          \hat A_0 = \pi,\ \hat A_1 = 2\pi/3,\ \hat A_2 = \pi/4

(Ramamoorthi & Hanrahan, "An efficient representation for irradiance environment
maps", SIGGRAPH 2001): the clamped cosine has 99 % of its energy in these bands, so
the error is about 1 % on average, more next to a small bright source (a sun), and
exact for a constant environment. The shader evaluates the same sum with the
:math:`\hat A_l L_{lm}` premultiplied (:func:`irradiance_coefficients`, 9 RGB rows).
"""
from __future__ import annotations

import numpy as np

from ..envmaps import uv_to_direction

#: the normalisation constants of Y_00, Y_1m, Y_2m (real SH)
_C0, _C1, _C2 = 0.5 / np.sqrt(np.pi), np.sqrt(3 / (4 * np.pi)), 0.5 * np.sqrt(15 / np.pi)
_C20, _C22 = 0.25 * np.sqrt(5 / np.pi), 0.25 * np.sqrt(15 / np.pi)
#: the clamped-cosine convolution weight of each of the nine coefficients (Â_l)
BAND_WEIGHTS = np.array([np.pi] + [2 * np.pi / 3] * 3 + [np.pi / 4] * 5)


def basis(directions) -> np.ndarray:
    """The nine real SH ``(N, 9)`` at unit *directions* ``(N, 3)``: Y00; Y1,-1..1 = (y, z, x);
    Y2,-2..2 = (xy, yz, 3z²−1, xz, x²−y²), each with its constant."""
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    return np.stack([np.full_like(x, _C0), _C1 * y, _C1 * z, _C1 * x, _C2 * x * y, _C2 * y * z,
                     _C20 * (3 * z * z - 1), _C2 * x * z, _C22 * (x * x - y * y)], axis=1)


def project(pixels: np.ndarray) -> np.ndarray:
    """``(9, 3)`` SH coefficients of an unrotated equirectangular map ``(H, 2H, 3)``: each
    texel constant, integrated over its band by 4-point Gauss–Legendre in cos θ (exact for
    the bands' polynomials in cos θ, so a constant map has exactly no band 1 or 2) and the
    midpoint rule over the columns (exact for the azimuthal harmonics of bands <= 2)."""
    p = np.asarray(pixels, dtype=np.float64)
    h, w = p.shape[:2]
    edges = np.cos(np.pi * np.arange(h + 1) / h)
    x, g = np.polynomial.legendre.leggauss(4)
    mid, half = (edges[:-1] + edges[1:]) / 2, (edges[:-1] - edges[1:]) / 2
    cos_t = mid[:, None] + half[:, None] * x[None, :]                           # (H, 4)
    weights = half[:, None] * g[None, :] * (2 * np.pi / w)                      # (H, 4) sr per column
    u = (np.arange(w) + 0.5) / w
    v = np.arccos(np.clip(cos_t, -1.0, 1.0)) / np.pi
    d = uv_to_direction(np.broadcast_to(u[None, None, :], v.shape + (w,)), np.broadcast_to(v[..., None], v.shape + (w,)))
    yw = basis(d.reshape(-1, 3)).reshape(h, 4, w, 9) * weights[:, :, None, None]
    return np.einsum("hgwk,hwc->kc", yw, p)


def irradiance_coefficients(coefficients: np.ndarray) -> np.ndarray:
    """``(9, 3)``: :math:`\\hat A_l L_{lm}`, the rows the shader dots with the basis."""
    return BAND_WEIGHTS[:, None] * np.asarray(coefficients, dtype=np.float64)


def irradiance(coefficients: np.ndarray, normals) -> np.ndarray:
    """Irradiance ``(N, 3)`` (>= 0) toward unit *normals* ``(N, 3)`` (in the map's frame)
    from the SH *coefficients* ``(9, 3)`` of :func:`project`."""
    return np.maximum(basis(normals) @ irradiance_coefficients(coefficients), 0.0)
