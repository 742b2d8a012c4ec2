r"""Lambert + K GGX lobes fitted to a BRDF: the analytic model a user would pick instead.

After A. Ngan, F. Durand, W. Matusik, "Experimental analysis of BRDF models",
EGSR 2005, who fitted such microfacet models to the MERL measurements (in a
cube-root-compressed space; here, like the homomorphic fit, in log space).

The model (each lobe the ``ggx`` / ``ggx-aniso`` model of
:mod:`brdfactor.models.cooktorrance1982`: Trowbridge–Reitz distribution,
height-correlated Smith masking, Schlick Fresnel of :math:`\omega_i\cdot h`):

.. math::

    \hat f_c(\omega_i, \omega_o) = \frac{k_{d,c}}{\pi}
        + \sum_{l=1}^{K} k_{s,lc}\, F(f_{0,lc}, \omega_i\cdot h)\,
          \frac{D_l(h)\, G_{2,l}(\omega_i, \omega_o)}{4\cos\theta_i\cos\theta_o},
    \qquad F(f_0, c) = f_0 + (1 - f_0)(1 - c)^5,

RGB :math:`k_d`, :math:`k_s`, :math:`f_0` (c the colour channel) and per lobe one
roughness :math:`\alpha` (isotropic sources) or :math:`(\alpha_x, \alpha_y)`
(anisotropic sources, ``source.isotropic`` False).

The fit minimises the weighted **log-space** squared error over the valid samples
:math:`(\omega_{i,n}, \omega_{o,n}, f_{nc})`,

.. math::

    E(\theta) = \sum_{n,c} w_n\,v_{nc}\,\big(\log(\hat f_c(\omega_{i,n}, \omega_{o,n}; \theta)
        + \varepsilon_c) - \log(f_{nc} + \varepsilon_c)\big)^2,
    \qquad \varepsilon_c = 10^{-3}\,\operatorname{median}_n f_{nc},

(:math:`v_{nc}` 1 for a valid measurement, 0 otherwise; :math:`w_n` the sample
weights of the homomorphic fit, :func:`brdfactor.factor.data.sample_weights`,
``solid-angle`` by default: 1 for random pairs, the data's cell weights for MERL)
with :func:`scipy.optimize.least_squares` (trust-region reflective, bounds
:math:`\alpha \in [10^{-3}, 1]`, :math:`k_d, k_s \ge 0`, :math:`f_0 \in [0, 1]`) and the
analytic Jacobian, from several deterministic starts: each start runs on a seeded
subset of :data:`SCREEN_ROWS` rows, the :data:`POLISH` best distinct minima are refined on all rows.
A two-lobe fit also starts from the one-lobe solution with a zero second lobe and keeps
that solution if nothing better is found, so its objective is never above the one-lobe
fit's on the same data.

The fitted :class:`MicrofacetFit` is a :class:`~brdfactor.base.source.BRDFSource`
whose terms are ordinary ``ggx`` / ``ggx-aniso`` models (each scaled so its parameters
are within the model's ranges), stored as float32 parameters:
``storage_bytes() = 4 × n_params``, ``texel_count = 0``.

>>> from brdfactor import open_source
>>> model = fit_ngan2005(open_source("ggx:alpha=0.2,kd=0.3,ks=0.5"), lobes=1)   # doctest: +SKIP
>>> model.meta["params"]                                                          # doctest: +SKIP
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .._io import load_npz, savez_atomic
from .._json import to_jsonable
from .._threads import blas_threads
from ..base.source import BRDFSource, require_source
from ..errors import FileFormatError, FitError, InputError
from ..factor.data import gather, sample_weights
from ..models.cooktorrance1982 import GGX, GGXAniso, ggx_d, ggx_lambda
from ..models._common import half_vector

REFERENCE = "Ngan, Durand & Matusik, EGSR 2005 (microfacet fits to MERL); GGX: Walter et al. 2007"
#: random pairs fitted when the source has no measurements to fit (or ``samples`` is None)
DEFAULT_PAIRS = 50_000
#: at most this many measurements are fitted (a seeded subset of a larger set, e.g. MERL's 1.46 M)
MAX_ROWS = 100_000
#: rows of the seeded subset on which every start is screened
SCREEN_ROWS = 6_000
#: starts refined on all rows after screening
POLISH = 2
#: screened errors within this relative distance of the best are the same minimum (polished once)
DISTINCT_REL = 1e-4
#: function evaluations of a screening run and of a polishing run
SCREEN_NFEV, POLISH_NFEV = 60, 100
#: relative decrease of the objective below which a run stops (a 1e-6 change of E is invisible)
FTOL = 1e-6
#: :math:`\varepsilon_c` of the objective relative to the channel's median value
EPS_REL = 1e-3
#: roughness bounds
ALPHA_MIN, ALPHA_MAX = 1e-3, 1.0
#: starting roughnesses of one-lobe fits, and (sharp, broad) pairs of two-lobe fits
STARTS_1 = (0.02, 0.08, 0.25, 0.6)
STARTS_2 = ((0.02, 0.2), (0.06, 0.4), (0.01, 0.08), (0.15, 0.7))
#: the starting Fresnel f0 of every lobe
F0_START = 0.5
FORMAT = "brdfactor-microfacet-fit"
VERSION = 1


# ----------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Layout:
    """Positions of the parameters in the flat vector θ.

    θ = [kd (3), then per lobe: roughness (1 isotropic, 2 anisotropic: αx, αy), f0 (3), ks (3)].
    """

    lobes: int
    aniso: bool

    @property
    def n_rough(self) -> int:
        return 2 if self.aniso else 1

    @property
    def per_lobe(self) -> int:
        return self.n_rough + 6

    @property
    def size(self) -> int:
        return 3 + self.lobes * self.per_lobe

    def lobe(self, theta, k: int):
        """``(ax, ay, f0 (3,), ks (3,))`` of lobe *k* of *theta*."""
        s = 3 + k * self.per_lobe
        r = theta[s:s + self.n_rough]
        ax, ay = (r[0], r[1]) if self.aniso else (r[0], r[0])
        o = s + self.n_rough
        return float(ax), float(ay), theta[o:o + 3], theta[o + 3:o + 6]

    def bounds(self):
        """``(lo, hi)`` arrays of :func:`scipy.optimize.least_squares`."""
        lo, hi = [0.0] * 3, [np.inf] * 3
        for _ in range(self.lobes):
            lo += [ALPHA_MIN] * self.n_rough + [0.0] * 6
            hi += [ALPHA_MAX] * self.n_rough + [1.0] * 3 + [np.inf] * 3
        return np.array(lo), np.array(hi)

    def pack(self, kd, lobes) -> np.ndarray:
        """θ from ``kd (3,)`` and lobes ``[(ax, ay, f0, ks), ...]``."""
        out = [np.broadcast_to(np.asarray(kd, float), (3,))]
        for ax, ay, f0, ks in lobes:
            out.append([ax, ay] if self.aniso else [ax])
            out += [np.broadcast_to(np.asarray(f0, float), (3,)), np.broadcast_to(np.asarray(ks, float), (3,))]
        return np.concatenate([np.ravel(a) for a in out])

    def names(self) -> list:
        """Names of the entries of θ (for diagnostics)."""
        out = [f"kd_{c}" for c in "rgb"]
        for k in range(self.lobes):
            out += [f"lobe{k}_alpha_x", f"lobe{k}_alpha_y"] if self.aniso else [f"lobe{k}_alpha"]
            out += [f"lobe{k}_f0_{c}" for c in "rgb"] + [f"lobe{k}_ks_{c}" for c in "rgb"]
        return out


# ----------------------------------------------------------------------------- the objective
class Objective:
    r"""The weighted log-space residuals of the fit and their analytic Jacobian.

    Parameters
    ----------
    wi, wo : (M, 3) float arrays
        Unit directions above the horizon.
    f : (M, 3) float array
        Reference values (only entries with ``valid`` are used).
    valid : (M, 3) bool array
    weight : (M,) float array
        Per-sample weights :math:`w_n` (≥ 0).
    layout : Layout

    Notes
    -----
    ``residuals(θ)`` is the ``(3M,)`` vector
    :math:`r_{nc} = \sqrt{w_n v_{nc}}\,(\log(\hat f_{nc} + \varepsilon_c) - \log(f_{nc} + \varepsilon_c))`
    (row-major over (n, c)); ``jacobian(θ)`` is ``(3M, P)``,
    :math:`\partial r_{nc}/\partial\theta = \sqrt{w_n v_{nc}}\,
    (\partial\hat f_{nc}/\partial\theta) / (\hat f_{nc} + \varepsilon_c)`.
    The objective :math:`E = \sum r^2`; :meth:`rms` is
    :math:`\sqrt{E / \sum_{nc} w_n v_{nc}}`, the weighted log RMSE of the fit.
    """

    def __init__(self, wi, wo, f, valid, weight, layout: Layout):
        self.layout = layout
        self.wi, self.wo = wi, wo
        self.h = half_vector(wi, wo)
        self.cos4 = 4.0 * wi[:, 2] * wo[:, 2]
        self.s5 = (1.0 - np.clip(np.einsum("ij,ij->i", wi, self.h), 0.0, 1.0)) ** 5
        self.valid = valid
        med = np.array([np.median(f[valid[:, c], c]) for c in range(3)])
        self.eps = EPS_REL * med
        self.logf = np.log(np.where(valid, f, 1.0) + self.eps)
        self.sw = np.sqrt(np.asarray(weight, float)[:, None] * valid)
        self.total_weight = float(np.sum(self.sw ** 2))
        self._cache = (None, None)

    def subset(self, rows) -> "Objective":
        """The same objective on *rows* only."""
        ob = object.__new__(Objective)
        ob.layout = self.layout
        for k in ("wi", "wo", "h", "cos4", "s5", "valid", "logf", "sw"):
            setattr(ob, k, getattr(self, k)[rows])
        ob.eps = self.eps
        ob.total_weight = float(np.sum(ob.sw ** 2))
        ob._cache = (None, None)
        return ob

    def with_layout(self, layout: Layout) -> "Objective":
        """The same data with another parameter layout."""
        ob = self.subset(slice(None))
        ob.layout = layout
        return ob

    def _lobe_terms(self, ax, ay):
        """``S = D G2 / (4 cos cos)`` (M,) and ``d log S / d(ax, ay)`` (2, M)."""
        h, wi, wo = self.h, self.wi, self.wo
        d = ggx_d(h, ax, ay)
        li, lo = ggx_lambda(wi, ax, ay), ggx_lambda(wo, ax, ay)
        g2 = 1.0 / (1.0 + li + lo)
        s = d * g2 / self.cos4
        t = (h[:, 0] / ax) ** 2 + (h[:, 1] / ay) ** 2 + h[:, 2] ** 2
        dlog = []
        for k, a in ((0, ax), (1, ay)):
            dlogd = -1.0 / a + 4.0 * h[:, k] ** 2 / (a ** 3 * t)
            # dΛ/da = a w_k² / (2 w_z² sqrt(1 + a2)), sqrt(1 + a2) = 2Λ + 1
            dlam = sum(a * w[:, k] ** 2 / (2.0 * w[:, 2] ** 2 * (2.0 * lam + 1.0))
                       for w, lam in ((wi, li), (wo, lo)))
            dlog.append(dlogd - g2 * dlam)  # d log G2 = -G2 (dΛi + dΛo)
        return s, np.array(dlog)

    def model(self, theta):
        """``(f̂ (M, 3), per-lobe (S, dlogS, F (M, 3)))`` at *theta*."""
        lay = self.layout
        fh = np.broadcast_to(theta[:3] / np.pi, (self.h.shape[0], 3)).copy()
        parts = []
        for k in range(lay.lobes):
            ax, ay, f0, ks = lay.lobe(theta, k)
            s, dlog = self._lobe_terms(ax, ay)
            fres = f0[None, :] + (1.0 - f0[None, :]) * self.s5[:, None]
            fh += ks[None, :] * fres * s[:, None]
            parts.append((s, dlog, fres))
        return fh, parts

    def _eval(self, theta):
        key = theta.tobytes()
        if self._cache[0] != key:
            self._cache = (key, self.model(theta))
        return self._cache[1]

    def residuals(self, theta) -> np.ndarray:
        """The ``(3M,)`` residual vector (class docstring)."""
        fh, _ = self._eval(theta)
        return (self.sw * (np.log(fh + self.eps) - self.logf)).ravel()

    def jacobian(self, theta) -> np.ndarray:
        """The ``(3M, P)`` Jacobian of :meth:`residuals` (class docstring)."""
        lay = self.layout
        fh, parts = self._eval(theta)
        g = self.sw / (fh + self.eps)  # (M, 3)
        m = g.shape[0]
        jac = np.zeros((m, 3, lay.size))
        for c in range(3):
            jac[:, c, c] = g[:, c] / np.pi
        for k, (s, dlog, fres) in enumerate(parts):
            _, _, _, ks = lay.lobe(theta, k)
            o = 3 + k * lay.per_lobe
            spec = g * ks[None, :] * fres * s[:, None]  # (M, 3): d r / d log S
            if lay.aniso:
                jac[:, :, o] = spec * dlog[0][:, None]
                jac[:, :, o + 1] = spec * dlog[1][:, None]
            else:
                jac[:, :, o] = spec * (dlog[0] + dlog[1])[:, None]
            o += lay.n_rough
            for c in range(3):
                jac[:, c, o + c] = g[:, c] * ks[c] * (1.0 - self.s5) * s
                jac[:, c, o + 3 + c] = g[:, c] * fres[:, c] * s
        return jac.reshape(3 * m, lay.size)

    def cost(self, theta) -> float:
        """:math:`E(\\theta) = \\sum r^2`."""
        r = self.residuals(theta)
        return float(r @ r)

    def rms(self, theta) -> float:
        """The weighted log RMSE :math:`\\sqrt{E / \\sum w v}` at *theta*."""
        return float(np.sqrt(self.cost(theta) / max(self.total_weight, 1e-300)))


# ----------------------------------------------------------------------------- the model
class MicrofacetFit(BRDFSource):
    """Lambert + K GGX lobes: a sum of ``ggx`` / ``ggx-aniso`` models (module docstring).

    Parameters
    ----------
    kd : (3,) array
        Lambert albedo (the term is ``kd / π``).
    lobes : list of ``(alpha_x, alpha_y, f0 (3,), ks (3,))``
        The GGX lobes.
    name : str
    meta : dict, optional
        Fit diagnostics (``params``, ``objective``, ``starts``, ...).
    anisotropic : bool or None
        Whether each lobe stores (αx, αy) (default: when some lobe has αx ≠ αy).

    Attributes
    ----------
    terms : list of (scale, AnalyticModel)
        ``f = Σ scale · model.eval``: each lobe a ``ggx`` (``alpha_x == alpha_y``) or
        ``ggx-aniso`` model, the first carrying ``kd``; *scale* ≥ 1 brings ``ks + kd``
        within the model's range [0, 1].
    texel_count : int
        0 (no textures).
    storage_8bit : str
        ``"float32"``: the parameters as stored; ``eval(..., quantize=...)`` with any
        value but None evaluates the float32-rounded parameters.
    """

    texel_count = 0
    storage_8bit = "float32"
    reciprocal = True

    def __init__(self, kd, lobes, name: str = "microfacet fit", meta: dict | None = None, anisotropic=None):
        self.kd = np.asarray(kd, dtype=np.float64).reshape(3)
        self.lobes = [(float(ax), float(ay), np.asarray(f0, float).reshape(3), np.asarray(ks, float).reshape(3))
                      for ax, ay, f0, ks in lobes]
        if not self.lobes:
            raise InputError("MicrofacetFit needs at least one lobe")
        self.name = name
        self.meta = dict(meta or {})
        self.isotropic = all(ax == ay for ax, ay, _, _ in self.lobes)
        self.anisotropic = (not self.isotropic) if anisotropic is None else bool(anisotropic)
        self.terms = self._terms(np.float64)
        self._stored = self._terms(np.float32)

    def _terms(self, dtype):
        def rd(v):  # the value as stored (float32) or as fitted (float64)
            return np.asarray(v, dtype).astype(np.float64)

        out = []
        for k, (ax, ay, f0, ks) in enumerate(self.lobes):
            kd = rd(self.kd) if k == 0 else np.zeros(3)
            ks, f0 = np.maximum(rd(ks), 0.0), np.clip(rd(f0), 0.0, 1.0)
            ax, ay = (float(np.clip(rd(a), ALPHA_MIN, ALPHA_MAX)) for a in (ax, ay))
            scale = max(1.0, float(np.max(ks + kd)))
            kw = {"f0": f0, "ks": ks / scale, "kd": kd / scale}
            model = GGX(alpha=ax, **kw) if ax == ay else GGXAniso(alpha_x=ax, alpha_y=ay, **kw)
            out.append((scale, model))
        return out

    @property
    def n_params(self) -> int:
        """Float parameters: kd (3) + per lobe f0, ks (6) and one (two if anisotropic) roughness."""
        return 3 + len(self.lobes) * (8 if self.anisotropic else 7)

    def storage_bytes(self, bits: int = 8) -> int:
        """Bytes of the stored model: every parameter a float32 (*bits* is ignored)."""
        return 4 * self.n_params

    def eval(self, wi, wo, *, check: bool = True, quantize=None) -> np.ndarray:
        """The BRDF (``BRDFSource.eval``); ``quantize`` not None: the float32 parameters."""
        terms = self.terms if quantize is None else self._stored
        return self._eval_above_horizon(lambda a, b: self._sum(terms, a, b), wi, wo, check)

    @staticmethod
    def _sum(terms, wi, wo):
        out = np.zeros((wi.shape[0], 3))
        for scale, m in terms:
            out += scale * m._eval(wi, wo)
        return out

    def _eval(self, wi, wo):
        return self._sum(self.terms, wi, wo)

    def specs(self) -> list:
        """``[(scale, spec string), ...]``: ``f = Σ scale · open_source(spec)``."""
        return [(s, m.spec()) for s, m in self.terms]

    def info(self) -> dict:
        d = super().info()
        d.update({"lobes": len(self.lobes), "terms": self.specs(), "storage_bytes": self.storage_bytes()})
        return d

    def save(self, path):
        """Write the parameters and ``meta`` to an ``.npz`` file, atomically; returns the path."""
        savez_atomic(path, format=np.array(FORMAT), version=np.array(VERSION, dtype=np.int64),
                     kd=self.kd, alpha=np.array([[ax, ay] for ax, ay, _, _ in self.lobes]),
                     f0=np.array([f0 for _, _, f0, _ in self.lobes]),
                     ks=np.array([ks for _, _, _, ks in self.lobes]), name=np.array(self.name),
                     anisotropic=np.array(self.anisotropic),
                     meta=np.array(json.dumps(to_jsonable(self.meta))))
        return path

    @classmethod
    def load(cls, path) -> "MicrofacetFit":
        """Read a file written by :meth:`save` (FileFormatError when it is not one)."""
        z = load_npz(path)
        if "format" not in z or str(z["format"]) != FORMAT or int(z.get("version", -1)) != VERSION:
            raise FileFormatError(path, f"not a {FORMAT} version {VERSION} file")
        lobes = [(a[0], a[1], f0, ks) for a, f0, ks in zip(z["alpha"], z["f0"], z["ks"])]
        return cls(z["kd"], lobes, str(z["name"]), json.loads(str(z["meta"])), bool(z["anisotropic"]))


# ----------------------------------------------------------------------------- the fit
def _fit_data(src, samples, seed, weights, progress):
    """The fit's rows ``(wi, wo, f, valid, w)`` (the arguments of :class:`Objective`) and a dict
    saying where they came from (``origin``, ``samples``, ``fitted_rows``, ``weights``)."""
    measured = getattr(src, "measured", False) and getattr(src, "sample_fit", True)
    if samples is None and not (measured and src.samples() is not None):
        samples = DEFAULT_PAIRS
    ss, origin = gather(src, samples, seed, progress)
    n = len(ss)
    if n == 0:
        raise FitError(f"{src.name}: the sample set is empty")
    w, how = sample_weights(weights, ss, origin)
    wi, wo = np.asarray(ss.wi, float), np.asarray(ss.wo, float)
    f = np.asarray(ss.f, float)
    valid = np.asarray(ss.valid, bool) & np.isfinite(f) & (f > 0)
    use = valid.any(axis=1) & (w > 0) & (wi[:, 2] > 0) & (wo[:, 2] > 0)
    rows = np.flatnonzero(use)
    if rows.size > MAX_ROWS:
        rows = np.sort(np.random.default_rng([int(seed), 0x6A1]).choice(rows, MAX_ROWS, replace=False))
    for c in range(3):
        if not valid[rows, c].any():
            raise FitError(f"{src.name}: channel {'RGB'[c]} has no valid value to fit")
    data = (wi[rows], wo[rows], f[rows], valid[rows], w[rows])
    return data, {"origin": origin, "samples": n, "fitted_rows": int(rows.size), "weights": how}


def _initial(ob: Objective, layout: Layout, alphas) -> np.ndarray:
    """A start: kd from the dark values, each lobe's ks matching the bright ones at roughness *alphas*."""
    f = np.exp(ob.logf)
    lo = np.array([np.quantile(f[ob.valid[:, c], c], 0.1) for c in range(3)])
    hi = np.array([np.quantile(f[ob.valid[:, c], c], 0.999) for c in range(3)])
    lobes = []
    for k, a in enumerate(alphas):
        ax, ay = (a if np.ndim(a) else (a, a))
        peak = 1.0 / (4.0 * np.pi * ax * ay)  # D(n) G2 / (4 cos cos) at normal incidence
        ks = np.maximum(hi - lo, 1e-6 * hi) / peak / (2.0 ** k)
        lobes.append((ax, ay, F0_START, ks / F0_START))
    return layout.pack(np.pi * 0.7 * lo, lobes)


def _solve(ob: Objective, x0, max_nfev: int):
    """One bounded trust-region run from *x0*; returns the ``OptimizeResult``."""
    lo, hi = ob.layout.bounds()
    x0 = np.clip(x0, lo, hi)
    # the SVD of a tall, narrow Jacobian: one BLAS thread (_threads: busy-waiting workers)
    with blas_threads(1):
        return least_squares(ob.residuals, x0, jac=ob.jacobian, bounds=(lo, hi), method="trf", x_scale="jac",
                             max_nfev=max_nfev, xtol=1e-8, ftol=FTOL, gtol=1e-8, tr_solver="exact")


def _starts(ob, layout, base):
    """``[(label, θ0), ...]`` of a fit: roughness starts (and anisotropic splits), plus *base* extended."""
    if layout.lobes == 1:
        alphas = [(a,) for a in STARTS_1]
    else:
        alphas = [tuple(p) for p in STARTS_2]
    out = []
    for al in alphas:
        out.append((f"alpha={'/'.join(f'{a:g}' for a in al)}", _initial(ob, layout, al)))
        if layout.aniso:
            for r in (2.0, 0.5):
                split = tuple((a * np.sqrt(r), a / np.sqrt(r)) for a in al)
                out.append((f"alpha={'/'.join(f'{a:g}' for a in al)} x/y={r:g}", _initial(ob, layout, split)))
    if base is not None:  # the one-lobe fit plus a sharper and a broader second lobe
        kd, (ax, ay, f0, ks) = base[:3], layout.lobe(base, 0)
        for r in (0.25, 3.0):
            lobe2 = (min(ax * r, ALPHA_MAX), min(ay * r, ALPHA_MAX), F0_START, 0.2 * ks * f0 / F0_START * r * r)
            out.append((f"one-lobe fit + lobe x{r:g}", layout.pack(kd, [(ax, ay, f0, ks), lobe2])))
    return out


def _extend(theta1, layout1: Layout, layout: Layout, lobe=(0.3, 0.3, F0_START, np.zeros(3))) -> np.ndarray:
    """*theta1* (of *layout1*) as a *layout* vector: its lobes, then copies of *lobe* (default: zero)."""
    lobes = [layout1.lobe(theta1, k) for k in range(layout1.lobes)]
    lobes += [lobe] * (layout.lobes - layout1.lobes)
    return layout.pack(theta1[:3], lobes)


def _multistart(ob: Objective, layout: Layout, seed: int, base=None):
    """Screen every start on a seeded subset, polish the best on all rows.

    Returns ``(θ, diagnostics dict)``; *base* (a θ of *layout*) is kept when no start beats it.
    """
    ob = ob.with_layout(layout)
    m = ob.h.shape[0]
    rows = np.sort(np.random.default_rng([int(seed), 0x5C4]).choice(m, SCREEN_ROWS, replace=False)) \
        if m > SCREEN_ROWS else slice(None)
    small = ob.subset(rows)
    screened = []
    for label, x0 in _starts(small, layout, base):
        r = _solve(small, x0, SCREEN_NFEV)
        screened.append({"start": label, "screen_rms": small.rms(r.x), "screen_nfev": int(r.nfev), "x": r.x})
    screened.sort(key=lambda s: s["screen_rms"])
    # polish the POLISH best distinct minima (starts that screened to the same error are one)
    polish = [s for i, s in enumerate(screened)
              if i == 0 or s["screen_rms"] > screened[0]["screen_rms"] * (1.0 + DISTINCT_REL)][:POLISH]
    best = None
    for s in polish:
        r = _solve(ob, s["x"], POLISH_NFEV)
        s.update({"rms": ob.rms(r.x), "nfev": int(r.nfev), "njev": int(r.njev or 0), "status": int(r.status),
                  "message": str(r.message)})
        if best is None or s["rms"] < best[0]:
            best = (s["rms"], r.x, s)
    if base is not None and ob.rms(base) <= best[0]:  # never worse than the fit it extends
        best = (ob.rms(base), base, {"start": "one-lobe fit + zero lobe (kept)", "nfev": 0, "njev": 0})
    starts = [{k: v for k, v in s.items() if k != "x"} for s in screened]
    return best[1], {"starts": starts, "selected": best[2]["start"], "nfev": best[2].get("nfev", 0),
                     "njev": best[2].get("njev", 0)}


def fit_ngan2005(source, *, lobes: int = 1, anisotropic=None, samples=None, seed: int = 0,
                 weights: str = "solid-angle", progress: bool = False) -> MicrofacetFit:
    r"""Fit Lambert + *lobes* GGX lobes to *source* in log space (module docstring).

    Parameters
    ----------
    source : BRDFSource
    lobes : {1, 2}
        GGX lobes (2: one fitted with one lobe first, then both; never a worse objective).
    anisotropic : bool or None
        ``(αx, αy)`` per lobe; default: when the source is anisotropic (``source.isotropic`` False).
    samples : None, int or SampleSet
        The fit data: None — the measurements of a measured source (at most :data:`MAX_ROWS`,
        a seeded subset), else :data:`DEFAULT_PAIRS` random pairs; an int — that many random
        pairs uniform in solid angle (seed ``[seed, 1]``, as the homomorphic fit); a SampleSet.
    seed : int
        Seeds the pairs and the screening subset: same seed, same model.
    weights : {"solid-angle", "uniform", "cosine"}
        Sample weights :math:`w_n` (:func:`brdfactor.factor.data.sample_weights`).
    progress : bool
        A progress bar while the source is evaluated.

    Returns
    -------
    MicrofacetFit
        ``meta``: ``params`` (kd, lobes), ``objective`` (kind, ``log_rmse`` — the weighted log
        RMSE :math:`\sqrt{E/\sum w v}` on the fitted rows —, ``cost`` E, ε), ``iterations``
        (function and Jacobian evaluations of the selected run), ``starts`` (every start's
        screening and polishing result), ``data`` (origin, counts, weights), ``fit_time_s``.
    """
    src = require_source(source, "fit_ngan2005")
    if int(lobes) not in (1, 2):
        raise InputError(f"ggx fit: lobes must be 1 or 2, got {lobes}")
    if weights not in ("solid-angle", "uniform", "cosine"):
        raise InputError(f"ggx fit: weights must be solid-angle, uniform or cosine, got {weights!r}")
    aniso = (not getattr(src, "isotropic", True)) if anisotropic is None else bool(anisotropic)
    t0 = time.perf_counter()
    data, info = _fit_data(src, samples, seed, weights, progress)
    lay1, lay = Layout(1, aniso), Layout(int(lobes), aniso)
    ob = Objective(*data, lay1)
    theta, diag = _multistart(ob, lay1, seed)
    runs = {"1": diag}
    if lay.lobes > 1:
        theta, diag = _multistart(ob, lay, seed, base=_extend(theta, lay1, lay))
        runs[str(lay.lobes)] = diag
    ob = ob.with_layout(lay)
    kd, lobe_params = theta[:3], [lay.lobe(theta, k) for k in range(lay.lobes)]
    meta = {
        "fit": "ngan2005", "reference": REFERENCE, "lobes": lay.lobes, "anisotropic": aniso,
        "params": {"kd": kd.tolist(), "lobes": [{"alpha_x": ax, "alpha_y": ay, "f0": f0.tolist(),
                                                 "ks": ks.tolist()} for ax, ay, f0, ks in lobe_params],
                   "names": lay.names(), "theta": theta.tolist()},
        "objective": {"kind": "sum_nc w_n v_nc (log(f_model + eps_c) - log(f + eps_c))^2 (scipy least_squares, "
                              "trf, analytic Jacobian)", "cost": ob.cost(theta), "log_rmse": ob.rms(theta),
                      "eps": ob.eps.tolist(), "eps_rel": EPS_REL},
        "iterations": {"nfev": diag["nfev"], "njev": diag["njev"]},
        "starts": runs, "data": info,
    }
    model = MicrofacetFit(kd, lobe_params, f"ggx{lay.lobes} fit of {src.name}", meta, aniso)
    model.meta["storage_bytes"] = model.storage_bytes()
    model.meta["fit_time_s"] = time.perf_counter() - t0
    return model


__all__ = ["MicrofacetFit", "Objective", "Layout", "fit_ngan2005", "REFERENCE", "DEFAULT_PAIRS"]
