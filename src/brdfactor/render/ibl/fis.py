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

**Tabulated weights.** For a fixed :math:`h_j` the weight
:math:`w_j(\omega_o) = 4\,\omega_{h,j}\,(f(\omega_j, \omega_o) - k_d)` is smooth in
:math:`\omega_o` (the sharp factor q(h) is constant along it), so it is tabulated on a
:data:`FIS_VIEW_RES`² parabolic map of :math:`\omega_o` (:func:`~.lobes.view_directions`) and
read bilinearly: the shader evaluates no BRDF, two lookups a tap (the weight and the layer),
:math:`L \mathrel{+}= w_j(\omega_o)\,(\omega_o\cdot h_j)\cos\theta_j\,P(\omega_j)`. Where
:math:`\omega_j` lies below the horizon the table holds f at the horizon, capped at the tap's
largest valid weight (the shader drops those taps; the cap keeps them from bleeding into
valid texels). Measured against the BRDF evaluated per tap (the aluminium, malachite and
phenolic auto models, sphere, four maps): −0.0 to −1.1 dB at 32² (aluminium at 16²: −1.4 to −7 dB).

**Merged taps.** Drawn from a sharp core, many taps fall within a fraction of the texel the
top layer resolves and read the same texels (the `fit --auto` model of aluminium: 57 of 128 taps
at the top layer, n = 2¹⁴). Taps within :data:`MERGE_SCALE` times the h-space radius of the
sharper one's filter, :math:`\tfrac12\sqrt{1/n + \sigma_t^2}` (n at
:math:`\omega_o\cdot h = \tfrac12`, clamped to the stack; :math:`\sigma_t` the RMS width of
a texel; half the angle, as h turns half as far as the reflected direction), become one tap:
:math:`\bar h \propto \sum_j \omega_{h,j} h_j`, :math:`\bar\omega_h = \sum_j \omega_{h,j}`,
and its tabulated weight is the members' sum,
:math:`\bar w(\omega_o) = \sum_j w_j(\omega_o)\,(\omega_o\cdot h_j)\cos\theta_j \,/\,
((\omega_o\cdot\bar h)\cos\bar\theta)`. Measured (CPU twins against Monte Carlo, 128-tap
patterns): aluminium's auto model 128 → 89 taps, 38.73 → 38.87 dB (sphere, royal_esplanade) and
48.56 → 48.55 (Venus, sky); phenolic's 128 → 101, 42.76 → 42.83 (sphere, venice); malachite's
128 → 125 (its lobes are broad); merged against unmerged images 58–74 dB.

The GPU textures: one ``N x 1`` rgba16float row of :math:`(h_x, h_y, h_z, \log_2\omega_{h})`
per tap (float16 keeps the small ω of sharp taps only as a logarithm; ``h`` is normalised
after the read, on the GPU and in the CPU twin alike), and an ``N``-layer array of the
weights, ``R x R`` rgba16float each (1 MB for 128 taps).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from . import sh
from .factored import FactoredSampler, reflect
from .lobes import _bilinear, view_directions
from .prefilter import DEFAULT_HEIGHT, EXPONENTS, lookup_layers

#: the default number of taps (the fewest :mod:`.tables` tries; against the exact lobe on the
#: residual of royal_esplanade, aluminium auto fit: 16 taps 34.7 dB, 32 taps 35.9, 64 taps 36.0)
FIS_TAPS = 32
#: view texels per side of the tabulated tap weights
FIS_VIEW_RES = 32
#: the most taps: one texture-array layer each, and WebGPU guarantees 256 layers
MAX_TAPS = 256
#: taps closer than this many h-space filter radii are merged (module docstring; 0: none);
#: against the unmerged taps: 1.0 lost nothing measurable, 2.0 up to 0.6 dB (aluminium)
MERGE_SCALE = 1.0


@dataclass
class FISTable:
    """The taps of :func:`fit_fis_table` (module docstring): unit half vectors ``h (M, 3)``,
    ``log2_omega (M,)`` (:math:`\\log_2 (1 / (N p_h(h_j)))`) and the tabulated weights
    ``weights (M, R, R, 3)`` over the view map, as the GPU reads them (float16); *M* ≤ *N*
    (``pattern``): a failed sample of the pattern is no tap (it would add 0), and taps that
    read the same texels are merged."""

    h: np.ndarray
    log2_omega: np.ndarray
    weights: np.ndarray
    #: the number of points of the pattern the taps came from (before failed ones dropped and merges)
    pattern: int = 0
    method = "fis"
    planar = False

    @property
    def taps(self) -> int:
        return int(self.h.shape[0])

    @property
    def shrink(self) -> float:
        """The view map's shrink (:func:`~.lobes.view_directions`: outer texel centres on the horizon)."""
        return 1.0 - 1.0 / self.weights.shape[1]

    def textures(self) -> list:
        """``(1, M, 4)`` float16: ``(h, log2 ω_h)`` per tap; ``(M, R, R, 4)`` float16: the weights
        (a texture array, one layer a tap)."""
        row = np.concatenate([self.h, self.log2_omega[:, None]], axis=1)[None]
        w = np.concatenate([self.weights, np.zeros(self.weights.shape[:3] + (1,))], axis=-1)
        return [np.ascontiguousarray(row.astype(np.float16)), np.ascontiguousarray(w.astype(np.float16))]

    @property
    def nbytes(self) -> int:
        return sum(t.nbytes for t in self.textures())

    def read(self):
        """``(h (M, 3) unit, ω_h (M,), weights (M, R, R, 3))`` from the float16 textures, as the
        shader reads them."""
        row, w = (t.astype(np.float64) for t in self.textures())
        t = row[0]
        return t[:, :3] / np.linalg.norm(t[:, :3], axis=1, keepdims=True), np.exp2(t[:, 3]), w[..., :3]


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


def fit_fis_table(material, taps: int = FIS_TAPS, *, view_res: int = FIS_VIEW_RES,
                  merge: float = MERGE_SCALE, rows: int = DEFAULT_HEIGHT) -> FISTable:
    """The fixed taps of *material* (a factored model with at least one h factor): the
    Hammersley pattern of *taps* points through its h densities' mixture, taps that read the
    same texels of a *rows*-row stack merged (:func:`merge_groups`, *merge* filter radii; 0: none), and their
    weights tabulated on a ``view_res``² view map (module docstring)."""
    taps = int(taps)
    if not 1 <= taps <= MAX_TAPS or not 2 <= int(view_res) <= 128:
        raise InputError(f"filtered importance sampling needs 1..{MAX_TAPS} taps and a view map of 2..128 texels, "
                         f"got {taps}, {view_res}")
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
    h = h[ok] / np.linalg.norm(h[ok], axis=1, keepdims=True)
    omega_h = 1.0 / (taps * p_h[ok])
    groups = merge_groups(h, omega_h, merge, rows)
    weights = tap_weights(material, h, omega_h, int(view_res), groups)
    h_bar, omega_bar = (np.array(x) for x in zip(*(_merged(h, omega_h, g) for g in groups)))
    return FISTable(h=h_bar, log2_omega=np.log2(omega_bar), weights=weights, pattern=taps)


def merge_groups(h: np.ndarray, omega_h: np.ndarray, scale: float = MERGE_SCALE, rows: int = DEFAULT_HEIGHT) -> list:
    """Taps that read the same texels of a *rows*-row stack, as index arrays (module
    docstring): sharpest first, each unassigned tap gathers the unassigned ones within
    *scale* times its filter's h-space radius. ``scale=0``: every tap alone."""
    if not scale > 0:
        return [np.array([j]) for j in range(h.shape[0])]
    sigma_texel = (np.pi / int(rows)) / np.sqrt(12.0)
    n = np.clip(2.0 * np.pi / (2.0 * omega_h) - 1.0, 1.0, EXPONENTS[-1])   # ωo·h = 1/2
    radius = float(scale) * 0.5 * np.sqrt(1.0 / n + sigma_texel ** 2)
    free = np.ones(h.shape[0], dtype=bool)
    groups = []
    for j in np.argsort(omega_h, kind="stable"):
        if free[j]:
            near = free & (h @ h[j] >= np.cos(radius[j]))
            groups.append(np.flatnonzero(near))
            free &= ~near
    return groups


def _merged(h: np.ndarray, omega_h: np.ndarray, g: np.ndarray) -> tuple:
    """The tap of group *g*: its ω-weighted mean half vector and summed solid angle."""
    m = (h[g] * omega_h[g, None]).sum(axis=0)
    return m / np.linalg.norm(m), float(omega_h[g].sum())


def tap_weights(material, h: np.ndarray, omega_h: np.ndarray, res: int, groups=None) -> np.ndarray:
    """``(M, res, res, 3)``: :math:`4\\omega_{h,j} (f(\\omega_j, \\omega_o) - k_d)` at the view
    map's texel centres, f at the horizon where ωj is below it, capped at the tap's largest
    valid weight (module docstring); with *groups* (:func:`merge_groups`), one weight per
    group: the members' sum where the merged tap is valid."""
    wo = view_directions(res)[0]
    kd = _kd(material)
    groups = [np.array([j]) for j in range(h.shape[0])] if groups is None else groups
    out = np.zeros((len(groups), wo.shape[0], 3))
    for k, g in enumerate(groups):
        if len(g) == 1:
            out[k] = _held_weight(material, wo, h[g[0]], omega_h[g[0]], kd)[0]
            continue
        w, valid, cos_bar = _held_weight(material, wo, *_merged(h, omega_h, g), kd)
        total = np.zeros_like(w)
        for j in g:
            wj, vj, cj = _held_weight(material, wo, h[j], omega_h[j], kd)
            total += wj * np.where(vj, cj, 0.0)[:, None]
        use = valid & (cos_bar > 1e-4)
        w[use] = total[use] / cos_bar[use, None]
        out[k] = np.minimum(w, w[use].max(axis=0) if use.any() else 0.0)
    return out.reshape(len(groups), res, res, 3)


def _held_weight(material, wo: np.ndarray, hj: np.ndarray, oj: float, kd: np.ndarray) -> tuple:
    """One tap over the views *wo*: its weight (f at the horizon where ωj is below it, capped
    at the largest valid weight), where it is valid, and :math:`(\\omega_o\\cdot h)\\cos\\theta_j`."""
    oh = wo @ hj
    wi = reflect(wo, np.broadcast_to(hj, wo.shape))
    valid = (oh > 0) & (wi[:, 2] > 0)
    cos_ = np.maximum(oh, 0.0) * np.maximum(wi[:, 2], 0.0)
    wi[:, 2] = np.maximum(wi[:, 2], 1e-3)
    wi /= np.linalg.norm(wi, axis=1, keepdims=True)
    w = 4.0 * oj * np.maximum(material.eval(wi, wo, check=False) - kd[None, :], 0.0)
    return np.minimum(w, w[valid].max(axis=0) if valid.any() else 0.0), valid, cos_


def _kd(material) -> np.ndarray:
    kd = getattr(material, "kd", None)
    return np.zeros(3) if kd is None else np.broadcast_to(np.asarray(kd, dtype=np.float64), (3,))


def fis_gather(lighting, table: FISTable, frames, wo: np.ndarray, material) -> np.ndarray:
    """The residual environment's part ``(N, 3)`` of the radiance (the CPU twin of the shader):
    frames ``(t, b, n)`` and local view directions *wo* ``(N, 3)`` of the points; *material*
    only gives kd (the taps' weights are tabulated)."""
    t, b, n = frames
    h, omega_h, weights = table.read()
    kd = _kd(material)
    out = kd[None, :] * sh.irradiance(lighting.sh, lighting.to_map(n))
    top = lighting.stack.shape[0] - 1
    st = 0.5 + 0.5 * table.shrink * wo[:, :2] / (1.0 + wo[:, 2:3])
    for hj, oj, wj in zip(h, omega_h, weights):
        oh = wo @ hj
        wi = reflect(wo, np.broadcast_to(hj, wo.shape))
        ok = (oh > 0) & (wi[:, 2] > 0)
        if not ok.any():
            continue
        level = np.clip(np.log2(np.maximum(2 * np.pi / (4.0 * oh[ok] * oj) - 1.0, 1.0)), 0.0, top)
        w = wi[ok]
        world = w[:, :1] * t[ok] + w[:, 1:2] * b[ok] + w[:, 2:3] * n[ok]
        out[ok] += _bilinear(wj, st[ok]) * (w[:, 2] * oh[ok])[:, None] * lookup_layers(
            lighting.stack, lighting.to_map(world), level)
    return out


__all__ = ["FISTable", "FIS_TAPS", "FIS_VIEW_RES", "MERGE_SCALE", "fit_fis_table", "fis_gather", "hammersley",
           "merge_groups", "tap_weights"]
