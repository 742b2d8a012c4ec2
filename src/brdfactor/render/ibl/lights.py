r"""Directional lights from an environment: key-light extraction and median cut.

:func:`extract_key_lights` finds the *compact* bright sources of a map (a sun): the
texels brighter than :data:`KEY_RATIO` times the mean luminance, grouped into
connected regions (wrapping in azimuth); a region of at most :data:`KEY_SOLID_ANGLE`
sr carrying at least :data:`KEY_SHARE` of the map's power becomes one directional
light at its power-weighted centroid with the power above the threshold,
:math:`E = \sum (L - L_{clip})\,\Delta\Omega` (RGB irradiance at normal incidence), and
its texels are clipped to the threshold (hue kept). Light and residual map together
carry exactly the original power. The real-time path shades the lights with the exact
BRDF (the point-light loop) and the smooth residual with prefiltered lobes: a source a
few degrees across is a delta function to a lobe tens of degrees wide, which no
prefiltered lobe reproduces pixel for pixel.

:func:`median_cut` (Debevec, "A median cut algorithm for light probe sampling", 2005)
splits the whole map into ``n`` regions of equal power, one light each: the
"environment as many lights" approach of :mod:`.realtime`.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from ...errors import InputError
from ..envmaps import EnvMap, get_envmap, rotation_y
from ..scene import Light

#: Rec. 709 luminance weights
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
#: a texel is "hot" above this multiple of the map's mean luminance
KEY_RATIO = 20.0
#: the largest solid angle (sr) of a region made a light (0.02 sr: a disc of 4.6° radius)
KEY_SOLID_ANGLE = 0.02
#: the smallest share of the map's power a light must carry
KEY_SHARE = 0.01
#: at most this many key lights (the brightest)
MAX_KEY_LIGHTS = 4


def _regions(hot: np.ndarray):
    """Connected regions of a boolean map, joined across the azimuth seam: labels, count."""
    lab, n = ndimage.label(hot)
    if n and hot[:, 0].any() and hot[:, -1].any():
        pairs = {(a, b) for a, b in zip(lab[:, 0], lab[:, -1]) if a and b and a != b}
        for a, b in sorted(pairs):
            lab[lab == max(a, b)] = min(a, b)
    return lab, n


def extract_key_lights(env, *, ratio: float = KEY_RATIO, max_solid_angle: float = KEY_SOLID_ANGLE,
                       min_share: float = KEY_SHARE, max_lights: int = MAX_KEY_LIGHTS):
    """``(residual, lights)``: the map with its compact bright sources clipped (an
    :class:`EnvMap` with the same rotation) and those sources as ``(direction (3,), rgb (3,))``
    in the map's own (unrotated) frame, brightest first (module docstring)."""
    env = get_envmap(env)
    p = env.pixels.astype(np.float64)
    d_omega = env.solid_angles()
    lum = p @ LUMINANCE
    total = float((lum * d_omega).sum())
    tau = ratio * total / (4 * np.pi)
    hot = lum > tau
    if total <= 0 or not hot.any():
        return env, []
    scale = np.where(hot, tau / np.maximum(lum, 1e-300), 1.0)
    excess = p * (1.0 - scale)[..., None] * d_omega[..., None]
    flat = EnvMap(env.pixels, name=env.name).directions()
    lab, n = _regions(hot)
    found = []
    for k in range(1, n + 1):
        m = lab == k
        power = excess[m].sum(axis=0)
        if not m.any() or d_omega[m].sum() > max_solid_angle or power @ LUMINANCE < min_share * total:
            continue
        c = (flat[m] * (excess[m] @ LUMINANCE)[:, None]).sum(axis=0)
        found.append((power @ LUMINANCE, c / np.linalg.norm(c), power, m))
    found = sorted(found, key=lambda x: -x[0])[:max(int(max_lights), 0)]
    if not found:
        return env, []
    clip = np.zeros_like(hot)
    for *_, m in found:
        clip |= m
    pixels = np.where(clip[..., None], p * scale[..., None], p).astype(np.float32)
    residual = EnvMap(pixels, rotation=env.rotation, name=f"{env.name} (key lights removed)")
    return residual, [(d, rgb) for _, d, rgb, _ in found]


def as_lights(sources, rotation: float = 0.0) -> list:
    """Directional :class:`~brdfactor.render.scene.Light` objects (world frame) of
    ``(direction, rgb)`` pairs in a map's frame, the map turned by *rotation* degrees."""
    r = rotation_y(rotation)
    return [Light("directional", r @ np.asarray(d, dtype=np.float64), np.asarray(rgb, dtype=np.float64))
            for d, rgb in sources]


def median_cut(env, n: int) -> list:
    """*n* (a power of two) directional lights of equal power that together carry the
    map's power (Debevec 2005), world frame (rotation applied); fewer where a region
    shrank to one texel."""
    env = get_envmap(env)
    n = int(n)
    if n < 1 or n & (n - 1) or n > 4096:
        raise InputError(f"median cut needs a power of two within 1..4096 lights, got {n}")
    p = env.pixels.astype(np.float64) * env.solid_angles()[..., None]     # power per texel
    lum = p @ LUMINANCE
    flat = EnvMap(env.pixels, name=env.name).directions()
    width = np.sin(np.pi * (np.arange(env.height) + 0.5) / env.height)    # a row's true width
    regions = [(0, env.height, 0, env.width)]
    while len(regions) < n:
        regions = [part for box in regions for part in _split(lum, width, box)]
    out = []
    for r0, r1, c0, c1 in regions:
        if r1 <= r0 or c1 <= c0:
            continue  # an empty region (a single texel cannot be cut): no light
        e, q = lum[r0:r1, c0:c1], p[r0:r1, c0:c1].reshape(-1, 3)
        c = (flat[r0:r1, c0:c1].reshape(-1, 3) * e.reshape(-1, 1)).sum(axis=0)
        if not np.linalg.norm(c) > 0:
            c = flat[(r0 + r1) // 2, (c0 + c1) // 2]
        out.append((c / np.linalg.norm(c), q.sum(axis=0)))
    return as_lights(out, env.rotation)


def _split(lum: np.ndarray, width: np.ndarray, box) -> list:
    """A region cut in two of equal power across its longer side (columns count by the
    cosine of latitude); a single texel cannot be cut: it comes back with an empty region."""
    r0, r1, c0, c1 = box
    if r1 <= r0 or c1 <= c0:
        return [box, box]
    e = lum[r0:r1, c0:c1]
    wide = (c1 - c0) * float(width[r0:r1].max()) > (r1 - r0)   # a column is π/H wide at the equator
    if (c1 - c0 if wide else r1 - r0) < 2:
        wide = not wide
    if (c1 - c0 if wide else r1 - r0) < 2:
        return [box, (r0, r0, c0, c0)]
    cum = np.cumsum(e.sum(axis=0 if wide else 1))
    k = int(np.clip(np.searchsorted(cum, cum[-1] / 2) + 1, 1, len(cum) - 1))
    if wide:
        return [(r0, r1, c0, c0 + k), (r0, r1, c0 + k, c1)]
    return [(r0, r0 + k, c0, c1), (r0 + k, r1, c0, c1)]
