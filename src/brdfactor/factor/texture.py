r"""Texture lookups exactly as a GPU performs them.

A texture of ``W`` columns and ``H`` rows is stored as an ``(H, W, C)`` array; texel
``(row j, column i)`` has its centre at :math:`s = (i + ½)/W,\ t = (j + ½)/H`.
Bilinear filtering with clamp-to-edge addressing (WebGPU ``filter: linear``,
``address_mode: clamp-to-edge``) reads

.. math::
   x = sW - ½,\quad i_0 = \lfloor x \rfloor,\quad \alpha = x - i_0,\quad
   T(s, t) = \sum_{a,b \in \{0,1\}} w_a(\alpha)\, w_b(\beta)\,
             T[\mathrm{clamp}(j_0 + b),\ \mathrm{clamp}(i_0 + a)]

with :math:`w_0(\alpha) = 1 - \alpha`, :math:`w_1(\alpha) = \alpha` and the clamp to
``[0, W-1]`` (``[0, H-1]`` for rows). Real GPUs quantise α, β to 8 fractional bits;
that deviation (< 1/512 of a texel step) is below 8-bit texel quantisation.

Each lookup is thus a row of 4 (texel index, weight) pairs: the row of the
factorization's linear system, and the same arithmetic the shader does.
"""
from __future__ import annotations

import numpy as np


def bilinear_taps_into(st: np.ndarray, width: int, height: int, idx: np.ndarray, w: np.ndarray,
                       offset: int = 0) -> None:
    """Bilinear taps written tap-major into ``idx (4, N)`` and ``w (4, N)`` (in place).

    The one implementation of the GPU's arithmetic (module docstring); the fit's rows
    and :func:`bilinear_weights` both call it, so they agree to the bit. ``offset``
    is added to every index (the texture's first unknown in a fit).
    """
    # the same operations as the formula above, in place on few temporaries
    x = np.multiply(st[:, 0], width)
    x -= 0.5
    y = np.multiply(st[:, 1], height)
    y -= 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    ax = np.subtract(x, x0, out=x)
    ay = np.subtract(y, y0, out=y)
    xi = x0.astype(np.int64)
    yi = y0.astype(np.int64)
    c1 = np.add(xi, 1)
    np.clip(c1, 0, width - 1, out=c1)
    c0 = np.clip(xi, 0, width - 1, out=xi)
    r1 = np.add(yi, 1)
    np.clip(r1, 0, height - 1, out=r1)
    r1 *= width
    r1 += offset
    r0 = np.clip(yi, 0, height - 1, out=yi)
    r0 *= width
    r0 += offset
    np.add(r0, c0, out=idx[0])
    np.add(r0, c1, out=idx[1])
    np.add(r1, c0, out=idx[2])
    np.add(r1, c1, out=idx[3])
    bx = np.subtract(1, ax, out=x0)
    by = np.subtract(1, ay, out=y0)
    np.multiply(bx, by, out=w[0])
    np.multiply(ax, by, out=w[1])
    np.multiply(bx, ay, out=w[2])
    np.multiply(ax, ay, out=w[3])


def bilinear_weights(st: np.ndarray, width: int, height: int | None = None):
    """Texel indices and weights of bilinear lookups with clamp-to-edge.

    Parameters
    ----------
    st : (N, 2) array
        Texture coordinates (s along columns, t along rows), any real values.
    width, height : int
        Texture size (``height`` defaults to ``width``).

    Returns
    -------
    idx : (N, 4) int64
        Flat texel indices ``row * width + col`` of the 4 taps.
    w : (N, 4) float64
        Their weights (non-negative, summing to 1).
    """
    height = width if height is None else height
    st = np.asarray(st, dtype=np.float64).reshape(-1, 2)
    idx = np.empty((4, st.shape[0]), dtype=np.int64)
    w = np.empty((4, st.shape[0]), dtype=np.float64)
    bilinear_taps_into(st, width, height, idx, w)
    return idx.T, w.T


def sample_texture(texture: np.ndarray, st: np.ndarray) -> np.ndarray:
    """Bilinear, clamp-to-edge lookup of an ``(H, W, C)`` texture at ``(N, 2)`` coords.

    Returns ``(N, C)``.
    """
    tex = np.asarray(texture)
    if tex.ndim == 2:
        tex = tex[:, :, None]
    h, w, c = tex.shape
    idx, wt = bilinear_weights(st, w, h)
    flat = tex.reshape(h * w, c)
    return np.einsum("nk,nkc->nc", wt, flat[idx])


def quantize_unorm8(texture: np.ndarray) -> np.ndarray:
    """Round texel values in [0, 1] to 8-bit unorm and back (what an ``rgba8unorm``
    texture holds): ``round(255 x) / 255``."""
    return np.round(np.clip(texture, 0.0, 1.0) * 255.0) / 255.0


def quantize_float16(texture: np.ndarray) -> np.ndarray:
    """Round texel values to IEEE half precision and back (an ``rgba16float`` texture)."""
    return np.asarray(texture, dtype=np.float16).astype(np.float64)


#: smallest texel value the float log model represents (zero texels of a .bfac file)
LOG8_FLOOR = 1e-30
#: largest log range (nats) of one log8 channel: texels more than 1e12 below the channel's
#: maximum are stored at that floor, so a zero texel cannot coarsen the whole channel's
#: step (e^(27.6/255) = 1.114 at most)
LOG8_MAX_SPAN = float(np.log(1e12))


def encode_log8(texture: np.ndarray):
    r"""Logarithmic 8-bit encoding of a positive ``(H, W, C)`` texture.

    Per channel *c*, with :math:`\ell_c = \max(\min \log T_c,\ \max \log T_c -`
    :data:`LOG8_MAX_SPAN`) and :math:`\sigma_c = \max \log T_c - \ell_c`,

    .. math:: u = \mathrm{round}\!\big(255\,(\log T - \ell_c)/\sigma_c\big),\qquad
              \hat T = \exp\!\big(\ell_c + \sigma_c\,\tilde u\big)

    where :math:`\tilde u` is the texture's bilinear lookup of :math:`u/255` (an
    ``rgba8unorm`` texture filtered by the GPU), so the decoded factor is the
    *geometric* bilinear interpolation of the texels — exactly the model of the
    homomorphic linear system (:math:`\log f = \sum_j \sum_k w_{jk} \log T_{jk}`,
    McCool et al. 2001, Sec. 3). The relative quantisation step is uniform,
    :math:`e^{\sigma/255}`, so texels many decades below the maximum keep their
    precision (a linear ``unorm8`` texture rounds everything below 1/510 to 0).

    Returns
    -------
    codes : (H, W, C) uint8
    lo, span : (C,) float64
        :math:`\ell` and :math:`\sigma` (0 for a constant channel).
    """
    t = np.asarray(texture, dtype=np.float64)
    lt = np.log(np.maximum(t, LOG8_FLOOR))
    flat = lt.reshape(-1, lt.shape[-1])
    hi = flat.max(axis=0)
    lo = np.maximum(flat.min(axis=0), hi - LOG8_MAX_SPAN)
    span = hi - lo
    scale = np.divide(255.0, span, out=np.zeros_like(span), where=span > 0)
    codes = np.clip(np.round((lt - lo) * scale), 0, 255).astype(np.uint8)
    return codes, lo, span


def quantize_srgb8(texture: np.ndarray) -> np.ndarray:
    """Round texel values in [0, 1] to an 8-bit sRGB texture and back (what an
    ``rgba8unorm-srgb`` texture holds; the GPU decodes before filtering, so lookups
    stay linear): ``decode(round(255 encode(x)) / 255)`` with the sRGB curve (IEC 61966-2-1)."""
    x = np.clip(texture, 0.0, 1.0)
    e = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)
    c = np.round(e * 255.0) / 255.0
    return np.where(c <= 0.04045, c / 12.92, np.power((c + 0.055) / 1.055, 2.4))
