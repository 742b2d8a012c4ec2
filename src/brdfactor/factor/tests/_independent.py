"""An independent, hand-written reference of the factored model, for planted-recovery
tests: its own direction sampling, half and difference vectors, parabolic map and GPU
bilinear lookup (texel centres, clamp-to-edge), written from the formulas of the paper
and of the WebGPU sampler — no code shared with ``brdfactor.factor`` or
``brdfactor.directions``, so a bug in the library's shared lookup arithmetic cannot hide
in the data that tests it.
"""
from __future__ import annotations

import numpy as np

from brdfactor.base.source import BRDFSource, SampleSet
from brdfactor.factor.layouts import LAYOUTS as REGISTERED

#: shrink of the 2001 database's parabolic map: s = 1/2 + 1/2 · 7/8 · x / (1 + z)
SHRINK = 7.0 / 8.0

#: the built-in layouts written out from the README (projection, texture) per factor: a
#: check of the registered definitions (test_independent.py); the reference itself reads
#: each layout's factor list (data, not arithmetic) from the registry, so a new layout
#: module is tested by planted recovery the moment it is registered
BUILTIN_LAYOUTS = {
    "pqp": [("wi", 0), ("h", 1), ("wo", 0)],
    "pqr": [("wi", 0), ("h", 1), ("wo", 2)],
    "pqpd": [("wi", 0), ("h", 1), ("wo", 0), ("d", 2)],
    "pqrd": [("wi", 0), ("h", 1), ("wo", 2), ("d", 3)],
    "pp": [("wi", 0), ("wo", 0)],
    "hd": [("h", 0), ("d", 1)],
}


def factors(layout: str) -> list:
    """``[(projection, texture), ...]`` of a registered layout."""
    return [tuple(f) for f in REGISTERED[layout].factors]


def n_textures(layout: str) -> int:
    return 1 + max(t for _, t in factors(layout))


def directions(n, rng, zmin=0.01):
    """n unit directions uniform in solid angle over the hemisphere z > zmin."""
    z = rng.uniform(zmin, 1.0, n)
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def pairs(n, seed, zmin=0.01):
    rng = np.random.default_rng([int(seed), 0x1D])
    return directions(n, rng, zmin), directions(n, rng, zmin)


def half(wi, wo):
    h = wi + wo
    return h / np.sqrt((h * h).sum(axis=1))[:, None]


def difference(wi, wo):
    """ωi in the frame (u, v, h): u = ∂h/∂θh, v = ∂h/∂φh normalised (Rusinkiewicz 1998)."""
    h = half(wi, wo)
    r = np.sqrt(h[:, 0] ** 2 + h[:, 1] ** 2)
    safe = np.where(r > 0, r, 1.0)
    c = np.where(r > 0, h[:, 0] / safe, 1.0)
    s = np.where(r > 0, h[:, 1] / safe, 0.0)
    u = np.stack([h[:, 2] * c, h[:, 2] * s, -r], axis=1)
    v = np.stack([-s, c, np.zeros_like(c)], axis=1)
    return np.stack([(wi * u).sum(1), (wi * v).sum(1), (wi * h).sum(1)], axis=1)


def project(name, wi, wo):
    return {"wi": lambda: wi, "wo": lambda: wo, "h": lambda: half(wi, wo), "d": lambda: difference(wi, wo)}[name]()


def parabolic(w):
    """(s, t) of the parabolic map with shrink 7/8."""
    return np.stack([0.5 + 0.5 * SHRINK * w[:, 0] / (1.0 + w[:, 2]),
                     0.5 + 0.5 * SHRINK * w[:, 1] / (1.0 + w[:, 2])], axis=1)


def bilinear(tex, st):
    """GPU bilinear lookup of an (H, W, C) texture: texel (row j, col i) centred at
    ((i + ½)/W, (j + ½)/H), taps clamped to the edge. Loop over the four taps."""
    H, W = tex.shape[:2]
    out = np.zeros((st.shape[0], tex.shape[2]))
    x = st[:, 0] * W - 0.5
    y = st[:, 1] * H - 0.5
    i0 = np.floor(x)
    j0 = np.floor(y)
    fx, fy = x - i0, y - j0
    for di, wx in ((0, 1.0 - fx), (1, fx)):
        for dj, wy in ((0, 1.0 - fy), (1, fy)):
            i = np.minimum(np.maximum(i0 + di, 0), W - 1).astype(int)
            j = np.minimum(np.maximum(j0 + dj, 0), H - 1).astype(int)
            out += (wx * wy)[:, None] * tex[j, i]
    return out


def model(textures, alpha, layout, wi, wo, interpolation="log"):
    """α ∏_j T_t(j)(parabolic(π_j)): geometric ("log") or linear lookups."""
    lg = np.log(np.broadcast_to(np.asarray(alpha, float), (wi.shape[0], 3))).copy()
    for proj, t in factors(layout):
        st = parabolic(project(proj, wi, wo))
        if interpolation == "log":
            lg += bilinear(np.log(textures[t]), st)
        else:
            lg += np.log(bilinear(textures[t], st))
    return np.exp(lg)


def smooth_log_texture(shape, seed, amp=0.7):
    """A positive texture with a smooth (non-linear) log, max 1 per channel."""
    rng = np.random.default_rng([int(seed), 0x7E])
    H, W = shape
    y, x = np.mgrid[0:H, 0:W]
    y, x = y / (H - 1), x / (W - 1)
    a, b, ph = rng.uniform(1.0, 2.5, 3), rng.uniform(1.0, 2.5, 3), rng.uniform(0, 2 * np.pi, 3)
    lg = amp * np.sin(a * x[..., None] + b * (y ** 2)[..., None] + ph) + 0.3 * rng.normal(size=3) * x[..., None]
    return np.exp(lg - lg.max(axis=(0, 1)))


def planted(layout, res=8, seed=0):
    """Planted textures (all different: p ≠ r, so pqr data are not reciprocal) and α."""
    texs = [smooth_log_texture((res, res), seed + 10 * k) for k in range(n_textures(layout))]
    return texs, np.array([2.0, 1.0, 0.5])


def rel_rms(a, b):
    return float(np.sqrt(np.mean(((a - b) / b) ** 2)))


class ExpLinear(BRDFSource):
    r"""log f = c + Σ_k g_k · (x, y)/(1+z) of projection k (parabolic coordinates, unshrunk):
    a log-*linear* function of the texture coordinates of every lookup, which log-bilinear
    interpolation on texel centres reproduces exactly wherever the lookups stay between the
    first and last texel centres — with shrink 7/8 (s ∈ [1/16, 15/16]) that is every
    direction for textures of ≥ 8 texels a side. Non-reciprocal when the ωi and ωo terms
    differ or a d term is present."""

    name = "exp-linear"

    def __init__(self, terms: dict, c=(0.5, 0.0, -0.5)):
        self.terms = {k: np.asarray(v, float).reshape(2, -1) for k, v in terms.items()}
        self.c = np.asarray(c, float)
        self.reciprocal = False
        self.isotropic = False

    def _eval(self, wi, wo):
        lg = np.broadcast_to(self.c, (wi.shape[0], 3)).copy()
        for proj, g in self.terms.items():
            w = project(proj, wi, wo)
            a, b = w[:, 0] / (1 + w[:, 2]), w[:, 1] / (1 + w[:, 2])
            lg += a[:, None] * g[0] + b[:, None] * g[1]
        return np.exp(lg)


class Measured(BRDFSource):
    """A scattered measured source: fixed samples of *inner* (not isotropic, no rotation)."""

    measured = True
    isotropic = False
    reciprocal = False

    def __init__(self, inner, n, seed=0, zmin=0.01):
        self.inner = inner
        self.name = f"measured {inner.name}"
        wi, wo = pairs(n, seed, zmin)
        self._ss = SampleSet(wi, wo, inner.eval(wi, wo))

    def samples(self):
        return self._ss

    def _eval(self, wi, wo):
        return self.inner.eval(wi, wo, check=False)


#: exactly representable non-reciprocal sources per layout (coefficients per channel)
EXACT_TERMS = {
    "pqr": {"wi": [[0.8, 0.5, 0.2], [-0.4, 0.1, 0.3]], "h": [[1.5, 1.0, 0.6], [0.3, -0.2, 0.9]],
            "wo": [[-0.7, 0.2, 0.4], [0.6, 0.5, -0.3]]},
    "hd": {"h": [[1.5, 1.0, 0.6], [0.3, -0.2, 0.9]], "d": [[0.9, -0.6, 0.4], [0.5, 0.8, -0.7]]},
    "pqpd": {"wi": [[0.8, 0.5, 0.2], [-0.4, 0.1, 0.3]], "h": [[1.5, 1.0, 0.6], [0.3, -0.2, 0.9]],
             "wo": [[0.8, 0.5, 0.2], [-0.4, 0.1, 0.3]], "d": [[0.9, -0.6, 0.4], [0.5, 0.8, -0.7]]},
    "pqrd": {"wi": [[0.8, 0.5, 0.2], [-0.4, 0.1, 0.3]], "h": [[1.5, 1.0, 0.6], [0.3, -0.2, 0.9]],
             "wo": [[-0.7, 0.2, 0.4], [0.6, 0.5, -0.3]], "d": [[0.9, -0.6, 0.4], [0.5, 0.8, -0.7]]},
}
