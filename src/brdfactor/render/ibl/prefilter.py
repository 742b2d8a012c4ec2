r"""Prefiltered environments: an equirectangular map convolved with isotropic lobes.

.. math:: P_K(\mathbf d) = \frac{\int K(\mathbf d\cdot\omega)\, L_{env}(\omega)\, d\omega}
                                {\int K(\mathbf d\cdot\omega)\, d\omega}

for every texel centre :math:`\mathbf d` of an ``H x 2H`` map (the convention of
:mod:`brdfactor.render.envmaps.envmap`, without its rotation: the shader rotates the
lookup direction). An isotropic kernel depends on the angle γ between the texel
directions only, :math:`\cos\gamma = \cos\theta_o\cos\theta_i + \sin\theta_o\sin\theta_i
\cos(\phi_i - \phi_o)`, so for one output row and one input row the sum over the input
columns is a circular convolution in φ: one FFT per row pair (:func:`convolve`). Exact
quadrature over the texels (no sampling noise); each output row's weights are normalised
to sum to 1, so a constant environment stays exactly constant (the white furnace).

:func:`phong_stack` filters with the normalised clamped cosine powers
:math:`K_n(\cos\gamma) = \tfrac{n+1}{2\pi}\max(\cos\gamma, 0)^n`, one layer per exponent of
:data:`EXPONENTS`: layer 0 (:math:`n = 1`) is the irradiance divided by π, the diffuse
term; the sharper layers are the specular lobes of :mod:`.lobes`.

**Rows.** A stack of more rows than :data:`BASE_ROWS` (the default, :data:`DEFAULT_HEIGHT`;
``prepare_environment(height=…)``, ``--env-rows``) filters each layer only at the rows its lobe
needs (:func:`filter_rows`: :data:`BASE_ROWS`, doubled while the lobe's σ spans fewer than
:data:`TEXELS_PER_SIGMA` texel RMS widths) and grows it to the stack's rows bilinearly, so a
broad layer costs what it costs at the base rows (the map is shrunk area-weighted, exactly:
the row and column edges nest). Why more rows: 128 rows' 1.4° texels blur what a sharp lobe
reflects. Measured on the RGL chm_orange's `fit --auto` model (sphere, royal_esplanade,
against Monte Carlo): FIS with the BRDF evaluated at 1024 taps scores 33.9 / 35.8 / 36.7 dB
with 128 / 256 / 512 rows, its 128-tap table 32.9 / 34.1 / 34.7; over the study's 64 cases
(``benchmarks/ibl-study-summary.md``) 256 rows against 128: −0.3 to +1.2 dB (Neural-BRDF
aluminium's auto model +0.04 to +1.18, the lobe tables ±0.00), at the same frame rate on
lavapipe and 4 × the memory (15.7 MB; prefiltering 2.5 s instead of 1.1 s for a 1k map).
"""
from __future__ import annotations

import numpy as np

from ...errors import InputError
from ..envmaps import EnvMap, direction_to_uv, get_envmap, uv_to_direction

#: the clamped-cosine exponents of the layers of :func:`phong_stack` (layer k: 2^k, up to
#: n = 16384, σ ≈ 0.45°: the sharp taps of :mod:`.fis` need layers sharper than the texels,
#: which bilinear lookups then resolve)
EXPONENTS = 2.0 ** np.arange(15)
#: the layers a lobe table fits (:mod:`.lobefit`, up to n = 1024): its one lobe per view loses more
#: in the tails than it gains in the core from a sharper layer (measured on the aluminium fit:
#: 26.9 dB with these, 24.7 / 23.9 dB with layers up to 2^12 / 2^14)
LOBE_EXPONENTS = EXPONENTS[:11]
#: rows every layer is filtered at, at least (columns: twice as many): 1.4° texels, which the
#: broad layers (n <= 2^8, σ >= 3.6°) span 8 texel RMS widths of and more
BASE_ROWS = 128
#: rows of the prefiltered maps by default (module docstring): 0.7° texels, the layers from
#: n = 2^9 up filtered at these rows, the broader ones at :data:`BASE_ROWS` and grown
DEFAULT_HEIGHT = 256
#: the most rows of a stack (a 1024-row stack of 15 layers is 252 MB as rgba16float)
MAX_HEIGHT = 1024
#: a layer is filtered at rows whose texels' RMS width is at most 1/this of its lobe's σ (a 0.5° disc
#: under n = 2^12: -55 / -19 / -5 % at its centre with 128 / 256 / 512 rows, 9 texels a σ at 512)
TEXELS_PER_SIGMA = 8.0
#: output rows convolved at once (bounds the temporary (rows, H, W) kernel arrays)
_ROWS = 16


def resample(env, height: int) -> np.ndarray:
    """The unrotated pixels of *env* at ``height x 2·height`` texels, float64: area-weighted
    (power-preserving: each new texel is the solid-angle mean of the old ones it overlaps)
    when shrinking, bilinear when growing."""
    env = get_envmap(env)
    height = int(height)
    if height < 2:
        raise InputError(f"a prefiltered map needs at least 2 rows, got {height}")
    pixels = env.pixels.astype(np.float64)
    h, w = env.height, env.width
    if h == height:
        return pixels
    if h < height:
        flat = EnvMap(env.pixels, name=env.name)
        i = (np.arange(height) + 0.5) / height
        j = (np.arange(2 * height) + 0.5) / (2 * height)
        return flat.radiance(uv_to_direction(*np.meshgrid(j, i)))
    rows = _overlap(np.cos(np.pi * np.arange(h + 1) / h), np.cos(np.pi * np.arange(height + 1) / height))
    cols = _overlap(np.arange(w + 1) / w, np.arange(2 * height + 1) / (2 * height))
    out = np.tensordot(np.tensordot(rows, pixels, axes=(1, 0)), cols, axes=(1, 1)).transpose(0, 2, 1)
    return out / (rows.sum(1)[:, None, None] * cols.sum(1)[None, :, None])


def _overlap(old_edges: np.ndarray, new_edges: np.ndarray) -> np.ndarray:
    """``(n_new, n_old)`` lengths of overlap of the intervals between monotone edges (the
    band areas in cos θ for rows: their solid angle up to the constant Δφ)."""
    lo_o, hi_o = np.minimum(old_edges[:-1], old_edges[1:]), np.maximum(old_edges[:-1], old_edges[1:])
    lo_n, hi_n = np.minimum(new_edges[:-1], new_edges[1:]), np.maximum(new_edges[:-1], new_edges[1:])
    return np.maximum(np.minimum(hi_n[:, None], hi_o[None, :]) - np.maximum(lo_n[:, None], lo_o[None, :]), 0.0)


def convolve(pixels: np.ndarray, kernel, support: float = np.pi) -> np.ndarray:
    """Convolve an unrotated equirectangular map ``(H, 2H, 3)`` with the isotropic
    *kernel* ``K(cos γ) -> weight`` (vectorised, >= 0; 0 beyond the angle *support*), by
    quadrature over the texels (module docstring). Returns the filtered map ``(H, 2H, 3)``."""
    p = np.asarray(pixels, dtype=np.float64)
    h, w = p.shape[:2]
    if p.ndim != 3 or w != 2 * h or p.shape[2] != 3:
        raise InputError(f"convolve needs an (H, 2H, 3) map, got {p.shape}")
    theta = np.pi * (np.arange(h) + 0.5) / h
    edges = np.cos(np.pi * np.arange(h + 1) / h)
    d_omega = (edges[:-1] - edges[1:]) * (2 * np.pi / w)
    cos_phi = np.cos(2 * np.pi * np.arange(w) / w)
    ct, st = np.cos(theta), np.sin(theta)
    spectrum = np.fft.rfft(p, axis=1).transpose(1, 0, 2)    # (W/2+1, H_in, 3)
    reach = int(np.ceil(min(float(support), np.pi) / (np.pi / h))) + 1
    out = np.empty_like(p)
    for s in range(0, h, _ROWS):
        o = slice(s, min(s + _ROWS, h))
        i = slice(max(s - reach, 0), min(o.stop + reach, h))  # the input rows within reach
        c = ct[o, None, None] * ct[None, i, None] + st[o, None, None] * st[None, i, None] * cos_phi
        k = np.asarray(kernel(np.clip(c, -1.0, 1.0)), dtype=np.float64) * d_omega[None, i, None]
        total = k.sum(axis=(1, 2), keepdims=True)
        if np.any(total <= 0):
            raise InputError("the kernel has no weight at some texel (is it >= 0 near cos γ = 1?)")
        khat = np.fft.rfft(k / total, axis=2).transpose(2, 0, 1)   # (W/2+1, rows, H_in); K even in Δφ
        out[o] = np.fft.irfft(np.matmul(khat, spectrum[:, i]), n=w, axis=0).transpose(1, 0, 2)
    return np.maximum(out, 0.0)


def phong_kernel(exponent: float):
    """The clamped cosine power :math:`\\max(\\cos\\gamma, 0)^n` (normalised by :func:`convolve`)."""
    n = float(exponent)
    return lambda c: np.maximum(c, 0.0) ** n


def phong_support(exponent: float, eps: float = 1e-7) -> float:
    """The angle beyond which :math:`\\cos^n\\gamma < \\epsilon` (the kernel's reach)."""
    return float(min(np.arccos(eps ** (1.0 / float(exponent))), np.pi / 2))


def phong_sigma(exponent: float) -> float:
    r"""The lobe's width per axis (rad): :math:`\cos^n\gamma \approx e^{-n\gamma^2/2}`, σ = 1/√n."""
    return 1.0 / np.sqrt(float(exponent))


def filter_rows(sigma: float, height: int) -> int:
    r"""The rows a layer of lobe width *sigma* (rad) is filtered at in a stack of *height* rows:
    *height* when it is at most :data:`BASE_ROWS`, else :data:`BASE_ROWS` doubled
    while a texel's RMS width :math:`\pi / (\text{rows}\sqrt{12})` exceeds
    σ / :data:`TEXELS_PER_SIGMA`, at most *height* (module docstring)."""
    height = int(height)
    rows = min(BASE_ROWS, height)
    while rows < height and np.pi / (rows * np.sqrt(12.0)) > float(sigma) / TEXELS_PER_SIGMA:
        rows *= 2
    return min(rows, height)


def filtered_layers(pixels: np.ndarray, filters) -> np.ndarray:
    """``(L, H, 2H, 3)`` float32: the unrotated map *pixels* ``(H, 2H, 3)`` convolved with each
    of *filters*, ``(kernel, support, sigma)`` (:func:`convolve`; kernel None: the map itself),
    each at :func:`filter_rows` of its *sigma* and grown to *H* rows (module docstring)."""
    p = np.asarray(pixels, dtype=np.float64)
    h = p.shape[0]
    shrunk = {h: p}
    out = []
    for kernel, support, sigma in filters:
        rows = filter_rows(sigma, h)
        if rows not in shrunk:
            shrunk[rows] = resample(EnvMap(p.astype(np.float32)), rows)
        layer = shrunk[rows] if kernel is None else convolve(shrunk[rows], kernel, support)
        out.append(layer if rows == h else resample(EnvMap(layer.astype(np.float32)), h))
    return np.stack(out).astype(np.float32)


def phong_stack(pixels: np.ndarray, exponents=EXPONENTS) -> np.ndarray:
    """The layers ``(L, H, 2H, 3)`` float32 of an unrotated map ``(H, 2H, 3)`` (e.g. from
    :func:`resample`) filtered with the normalised clamped cosine powers of *exponents*
    (above :data:`BASE_ROWS` rows, each at the rows it needs: :func:`filtered_layers`)."""
    return filtered_layers(pixels, [(phong_kernel(n), phong_support(n), phong_sigma(n)) for n in exponents])


def lookup(image: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Bilinear lookup ``(N, 3)`` of an unrotated equirectangular ``image (H, 2H, C)`` toward
    *directions* ``(N, 3)`` (already in the map's frame): texel centres, wrapping in
    azimuth, clamped at the poles, as :meth:`EnvMap.radiance` and the GPU sampler do."""
    h, w = image.shape[:2]
    uv = direction_to_uv(directions)
    x, y = uv[:, 0] * w - 0.5, uv[:, 1] * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    tx, ty = (x - x0)[:, None], (y - y0)[:, None]
    j0 = x0.astype(np.int64) % w
    j1 = (j0 + 1) % w
    i0 = np.clip(y0.astype(np.int64), 0, h - 1)
    i1 = np.clip(y0.astype(np.int64) + 1, 0, h - 1)
    top = (1 - tx) * image[i0, j0] + tx * image[i0, j1]
    return (1 - ty) * top + ty * ((1 - tx) * image[i1, j0] + tx * image[i1, j1])


def lookup_layers(stack: np.ndarray, directions: np.ndarray, level: np.ndarray) -> np.ndarray:
    """``(N, 3)``: the layers of *stack* ``(L, H, 2H, 3)`` at fractional *level* ``(N,)``
    (clamped to ``[0, L-1]``), linear between the two nearest layers, toward *directions*."""
    level = np.clip(np.asarray(level, dtype=np.float64), 0.0, stack.shape[0] - 1)
    lo = np.floor(level).astype(np.int64)
    hi = np.minimum(lo + 1, stack.shape[0] - 1)
    t = (level - lo)[:, None]
    out = np.zeros((directions.shape[0], 3))
    for k in np.unique(np.concatenate([lo, hi])):
        a, b = lo == k, (hi == k) & (t[:, 0] > 0)
        if a.any():
            out[a] += (1 - t[a]) * lookup(stack[k], directions[a])
        if b.any():
            out[b] += t[b] * lookup(stack[k], directions[b])
    return out
