r"""Filtered importance sampling: the specular part of a factored BRDF under the prefiltered layers.

After Křivánek & Colbert, "Real-time shading with filtered importance sampling" (EGSR 2008;
GPU Gems 3, ch. 20, 2007): the lighting integral of the BRDF's specular part is estimated with
*N* directions :math:`\omega_j` drawn from the BRDF, each reading the prefiltered environment
(:mod:`.prefilter`) with the clamped-cosine lobe that covers its share of the solid angle,

.. math:: L(\omega_o) \approx k_d\,E(n) + \sum_{j=1}^{N} \bigl(f(\omega_j, \omega_o) - k_d\bigr)
          \cos\theta_j\;\Omega_j\;P_{n(\Omega_j)}(\omega_j),
          \qquad \Omega_j = \frac{1}{N\,p(\omega_j)}, \quad n(\Omega) = \frac{2\pi}{\Omega} - 1

(:math:`K_n` spans :math:`\int K_n / \max K_n = 2\pi/(n+1)` sr; the layer is
:math:`\log_2 n`, clamped to the stack). The directions come from the model's own half-vector
densities (:class:`~.factored.FactoredSampler` without its cosine part; Lawrence et al. 2004)
at one fixed Hammersley pattern of *N* points, the same at every pixel, so the half vectors
:math:`h_j` and their densities are material constants: :math:`\omega_j = 2(\omega_o\cdot h_j)h_j
- \omega_o`, :math:`p(\omega_j) = p_h(h_j) / (4\,\omega_o\cdot h_j)`, hence
:math:`\Omega_j = 4(\omega_o\cdot h_j)\,\omega_{h,j}` with :math:`\omega_{h,j} = 1/(N p_h(h_j))`.
Taps whose :math:`\omega_j` falls below the horizon count 0 (the failed samples of the
estimator). The diffuse part gathers the SH irradiance :math:`E` (:mod:`.sh`). An anisotropic
model's 2-D h densities give anisotropic taps: its highlights stay stretched.

Why (measured, :mod:`.realtime`): the lobe table holds one prefiltered lobe about one axis per
view. The `fit --auto` model of Neural-BRDF aluminium has a 0.3° core with tails out to 30°,
stretched in the plane of incidence at oblique views: no single lobe fits it (26.9 dB against
its own Monte Carlo on the sphere under royal_esplanade, residual environment only; the exact
lobe on the same 128-row map scores 40.1 dB). 32 taps reach 35.9 dB once the stack has layers
up to :math:`n = 2^{14}` (with the stack's old top, :math:`n = 1024`, they stop at 31 dB: the
core needs sharper layers than any lobe-table texel uses).

The GPU texture (one ``N x 1`` rgba16float row): :math:`(h_x, h_y, h_z, \log_2\omega_{h})`
per tap (float16 keeps the small ω of sharp taps only as a logarithm); ``h`` is normalised
after the read, on the GPU and in the CPU twin alike.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from . import sh
from .factored import FactoredSampler
from .prefilter import lookup_layers

#: the default number of taps (the fewest :mod:`.tables` tries; against the exact lobe on the
#: residual of royal_esplanade, aluminium auto fit: 16 taps 34.7 dB, 32 taps 35.9, 64 taps 36.0)
FIS_TAPS = 32


@dataclass
class FISTable:
    """The taps of :func:`fit_fis_table` (module docstring): unit half vectors ``h (M, 3)`` and
    ``log2_omega (M,)``, :math:`\\log_2 (1 / (N p_h(h_j)))`, as the GPU reads them (float16);
    *M* ≤ *N*: a failed sample of the pattern is no tap (it would add 0)."""

    h: np.ndarray
    log2_omega: np.ndarray
    method = "fis"
    planar = False
    shrink = 1.0

    @property
    def taps(self) -> int:
        return int(self.h.shape[0])

    def textures(self) -> list:
        """One ``(1, N, 4)`` float16 texture: ``(h, log2 ω_h)`` per tap."""
        row = np.concatenate([self.h, self.log2_omega[:, None]], axis=1)[None]
        return [np.ascontiguousarray(row.astype(np.float16))]

    @property
    def nbytes(self) -> int:
        return sum(t.nbytes for t in self.textures())

    def read(self):
        """``(h (N, 3) unit, ω_h (N,))`` from the float16 texture, as the shader reads them."""
        t = self.textures()[0][0].astype(np.float64)
        return t[:, :3] / np.linalg.norm(t[:, :3], axis=1, keepdims=True), np.exp2(t[:, 3])


def hammersley(n: int) -> np.ndarray:
    """``(n, 2)`` points: ``((j + ½)/n, radical inverse of j in base 2)``."""
    j = np.arange(int(n), dtype=np.uint64)
    rev = np.zeros(int(n))
    bits, k = j.copy(), 0.5
    while bits.any():
        rev += (bits & np.uint64(1)).astype(np.float64) * k
        bits >>= np.uint64(1)
        k *= 0.5
    return np.stack([(j.astype(np.float64) + 0.5) / n, rev], axis=1)


def fit_fis_table(material, taps: int = FIS_TAPS) -> FISTable:
    """The fixed taps of *material* (a factored model with at least one h factor): the
    Hammersley pattern through its h densities' mixture (module docstring)."""
    taps = int(taps)
    if not 1 <= taps <= 1024:
        raise InputError(f"filtered importance sampling needs 1..1024 taps, got {taps}")
    try:
        sampler = FactoredSampler(material, cosine=0.0)
    except InputError as exc:
        raise InputError(f"filtered importance sampling: the model's half-vector density is unusable ({exc})") from None
    if not sampler.densities or sampler.shares[-1] > 0:
        raise InputError("filtered importance sampling needs a model with a half-vector (h) factor; "
                         "this one has none (use the lobe table: method 'lobe')")
    shares = np.asarray(sampler.shares[:-1], dtype=np.float64)
    edges = np.concatenate([[0.0], np.cumsum(shares)])
    u = hammersley(taps)
    pick = np.clip(np.searchsorted(edges, u[:, 0], side="right") - 1, 0, shares.size - 1)
    u0 = np.clip((u[:, 0] - edges[pick]) / shares[pick], 0.0, 1.0 - 1e-12)
    h = np.zeros((taps, 3))
    for k, density in enumerate(sampler.densities):
        m = pick == k
        if m.any():
            h[m] = density.sample(np.stack([u0[m], u[m, 1]], axis=1))[0]
    p_h = sum(s * d.pdf(h) for s, d in zip(shares, sampler.densities))
    ok = (p_h > 0) & (h[:, 2] > 0)   # a failed sample (outside the map, below the horizon) counts 0
    if not ok.any():
        raise InputError("every tap of the half-vector density failed (an empty texture?)")
    return FISTable(h=h[ok] / np.linalg.norm(h[ok], axis=1, keepdims=True), log2_omega=-np.log2(taps * p_h[ok]))


def fis_gather(lighting, table: FISTable, frames, wo: np.ndarray, material, *, quantize=None) -> np.ndarray:
    """The residual environment's part ``(N, 3)`` of the radiance (the CPU twin of the shader):
    frames ``(t, b, n)`` and local view directions *wo* ``(N, 3)`` of the points."""
    t, b, n = frames
    h, omega_h = table.read()
    kd = np.zeros(3) if getattr(material, "kd", None) is None else np.broadcast_to(material.kd, (3,))
    out = kd[None, :] * sh.irradiance(lighting.sh, lighting.to_map(n))
    top = lighting.stack.shape[0] - 1
    kw = {} if quantize is None else {"quantize": quantize}
    for hj, oj in zip(h, omega_h):
        oh = wo @ hj
        wi = 2.0 * oh[:, None] * hj[None, :] - wo
        ok = (oh > 0) & (wi[:, 2] > 0)
        if not ok.any():
            continue
        omega = 4.0 * oh[ok] * oj
        level = np.clip(np.log2(np.maximum(2 * np.pi / omega - 1.0, 1.0)), 0.0, top)
        w = wi[ok]
        world = w[:, :1] * t[ok] + w[:, 1:2] * b[ok] + w[:, 2:3] * n[ok]
        f = np.maximum(material.eval(w, wo[ok], check=False, **kw) - kd[None, :], 0.0)
        out[ok] += f * (w[:, 2] * omega)[:, None] * lookup_layers(lighting.stack, lighting.to_map(world), level)
    return out


__all__ = ["FISTable", "FIS_TAPS", "fit_fis_table", "fis_gather", "hammersley"]
