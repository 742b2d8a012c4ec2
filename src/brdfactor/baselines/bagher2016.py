r"""The non-parametric factor microfacet model (``npf``) fitted to an isotropic BRDF.

After M. M. Bagher, J. Snyder, D. Nowrouzezahrai, "A Non-Parametric Factor Microfacet
Model for Isotropic BRDFs", ACM Transactions on Graphics 35(5), 2016: the microfacet
model's structure with each factor a 1-D table instead of a parametric formula,

.. math::

    \hat f_c(\omega_i, \omega_o) = k_{d,c} + k_{s,c}\,
        \frac{D_c(\theta_h)\, F_c(\theta_d)\, G_c(\theta_i)\, G_c(\theta_o)}
             {4\cos\theta_i\cos\theta_o}

(c the colour channel; :math:`\theta_h` the half vector's polar angle, :math:`\theta_d`
the angle between :math:`\omega_i` and h, :math:`\theta_i, \theta_o` the elevations of
the two directions; 0 below the horizon). :math:`k_d` is the diffuse BRDF value itself
(sr⁻¹, no :math:`1/\pi`). Reciprocal by construction: one G table serves both directions.

Tables (:data:`BINS`: 90 entries each, like the paper's 90 samples per factor), one per
colour channel as in the paper (its "3.2 KB per BRDF" is 3 factors × 90 × RGB float32):

* ``D`` (n_D, 3) at :math:`s = \sqrt{\theta_h / (\pi/2)}` — the square-root warp of
  MERL's :math:`\theta_h` axis, entries at :math:`s_k = k/(n_D - 1)`;
* ``F`` (n_F, 3) at :math:`u = \theta_d / (\pi/2)`, entries at :math:`k/(n_F - 1)`;
* ``G`` (n_G, 3) at :math:`u = \theta / (\pi/2)`, entries at :math:`k/(n_G - 1)`;

read by linear interpolation of the values between neighbouring entries (clamped at the
ends). Per-channel D and G (not only F) keep a chromatic lobe shape — e.g. a metal whose
broad and sharp reflections differ in colour — and make the three channels independent fits.
The gauge is fixed after the fit: :math:`G_c(0) = 1`, :math:`F_c(0) = 1` and
:math:`\int D_c(\theta_h)\cos\theta_h\,d\omega_h = 1`, the scale in :math:`k_{s,c}`.

Storage (:meth:`NPFModel.storage_bytes`): at 8 bits (the evaluation's figure, the
project's convention) every table entry is one log8 code per channel
(:func:`brdfactor.factor.texture.encode_log8`: per table and channel a float32 offset and
span), plus float32 kd and ks: ``(n_D + n_F + n_G) · 3 + 4 · (6 + 2 · 3 · 3)`` = 906 bytes
at 90 bins; as float32 tables ``(n_D + n_F + n_G) · 3 · 4 + 4 · 6`` = 3264 bytes.
``texel_count`` = n_D + n_F + n_G (entries per channel).

The fit minimises, per channel, the weighted **log-space** squared error over the valid
samples (as :mod:`.ngan2005`; :math:`w_n` the sample weights of
:func:`brdfactor.factor.data.sample_weights`, ``solid-angle`` by default),

.. math::

    E_c = \sum_n w_n\,\big(\log(\hat f_{nc} + \varepsilon_c) - \log(f_{nc} + \varepsilon_c)\big)^2
        + \mu_c \sum_{T \in \{D, F, G\}} \sum_k (\log T_{k-1} - 2\log T_k + \log T_{k+1})^2,
    \qquad \varepsilon_c = 10^{-3}\operatorname{median}_n f_{nc},

with :math:`\mu_c` = ``smooth`` :math:`\cdot\sum_n w_n` (:data:`SMOOTH`), over the logs of the
table entries (so the tables stay positive) and :math:`\log k_d`, by Levenberg–Marquardt
with the sparse analytic Jacobian (each sample touches 2 entries of D, 2 of F, 2 + 2 of G
and kd). Starts: a linear least-squares fit of the log tables to :math:`\log(f - k_d^0)`
for :math:`k_d^0` a low quantile of f (:data:`KD_QUANTILE`) and for :math:`k_d^0 \approx 0`;
each screened on a seeded subset of :data:`SCREEN_ROWS` rows, the best polished on all.

>>> from brdfactor import open_source
>>> model = fit_bagher2016(open_source("ggx:alpha=0.2,kd=0.3,ks=0.5"))   # doctest: +SKIP
>>> model.storage_bytes(8), model.meta["objective"]["log_rmse"]         # doctest: +SKIP
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, fields

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve

from .._io import load_npz, savez_atomic
from .._json import to_jsonable
from .._threads import blas_threads
from ..base.source import BRDFSource, require_source
from ..directions import half_vector
from ..errors import FileFormatError, FitError, InputError
from ..factor.data import gather, sample_weights
from ..factor.texture import encode_log8

REFERENCE = ("Bagher, Snyder & Nowrouzezahrai, A Non-Parametric Factor Microfacet Model for Isotropic "
             "BRDFs, ACM TOG 35(5), 2016")
#: entries of each table (D, F, G), as the paper's 90 samples per factor
BINS = 90
#: random pairs fitted when the source has no measurements to fit (or ``samples`` is None)
DEFAULT_PAIRS = 100_000
#: at most this many rows are fitted (a seeded subset of a larger set, e.g. MERL's 1.46 M). More
#: rows hardly change the model (held-out log RMSE, 30 000 pairs of seed 1, 50 000 / 100 000 /
#: 200 000 fit pairs: chrome 0.1866 / 0.1865 / 0.1862, black-phenolic 0.1732 / 0.1725 / 0.1723)
#: and the time grows with them (3.3 / 4.9 / 8.4 s)
MAX_ROWS = 100_000
#: rows of the seeded subset on which every start is screened
SCREEN_ROWS = 20_000
#: smoothness weight of the second differences of the log tables, relative to Σ w. Chosen on
#: held-out pairs (30 000, seed 1; not the evaluation's) of Neural-BRDF gold-paint, chrome,
#: blue-fabric, black-phenolic, log RMSE: 1e-5 → 0.065, 0.187, 0.087, 0.173; 1e-4 → 0.066,
#: 0.187, 0.088, 0.173; 1e-3 → 0.082, 0.195, 0.104, 0.177; 0 → 0.067, 0.187, 0.089, 0.173
#: (the penalty mainly fills bins few samples reach, e.g. D at θh < 0.1°)
SMOOTH = 1e-5
#: :math:`\varepsilon_c` of the objective relative to the channel's median value
EPS_REL = 1e-3
#: the quantile of f whose 0.8 × is the kd of the first start
KD_QUANTILE = 0.02
#: kd is at least this × ε (log kd is fitted; "kd = 0" starts here)
KD_FLOOR_REL = 1e-4
#: Levenberg–Marquardt iterations of a screening run and of the polishing run
SCREEN_ITER, POLISH_ITER = 40, 60
#: relative decrease of the objective below which a run stops
FTOL = 1e-7
#: the 8-bit encoding of the tables, the evaluation's ``quantize`` argument
STORAGE_8BIT = "log8"
FORMAT = "brdfactor-npf-fit"
VERSION = 1
_WEIGHTS = ("solid-angle", "uniform", "cosine")
_HALF_PI = 0.5 * np.pi


# ----------------------------------------------------------------------------- geometry
def lerp_index(u, n: int):
    """Linear-interpolation taps of coordinates *u* (clamped to [0, 1]) on *n* entries at
    ``k / (n - 1)``: ``(j (M,) int, t (M,))``, the value ``(1 - t) T[j] + t T[j + 1]``."""
    x = np.clip(np.asarray(u, float), 0.0, 1.0) * (n - 1)
    j = np.minimum(np.floor(x).astype(np.int64), n - 2)
    return j, x - j


def lookup(table, j, t):
    """``(1 - t) T[j] + t T[j + 1]`` of a ``(n, C)`` table: ``(M, C)``."""
    return (1.0 - t)[:, None] * table[j] + t[:, None] * table[j + 1]


def npf_coordinates(wi, wo):
    r"""Table coordinates of pairs above the horizon.

    Parameters
    ----------
    wi, wo : (M, 3) float arrays
        Unit directions, ``z > 0``.

    Returns
    -------
    s_h, u_d, u_i, u_o : (M,) arrays
        :math:`\sqrt{\theta_h/(\pi/2)}`, :math:`\theta_d/(\pi/2)`, :math:`\theta_i/(\pi/2)`,
        :math:`\theta_o/(\pi/2)`, all in [0, 1].
    inv4cc : (M,) array
        :math:`1 / (4\cos\theta_i\cos\theta_o)`.
    """
    h = half_vector(wi, wo)

    def polar(w):  # accurate near the pole and the horizon
        return np.arctan2(np.hypot(w[:, 0], w[:, 1]), w[:, 2])

    th = polar(h)
    cd = np.clip(np.einsum("ij,ij->i", wi, h), -1.0, 1.0)
    td = np.arctan2(np.linalg.norm(np.cross(wi, h), axis=1), cd)
    return (np.sqrt(th / _HALF_PI), td / _HALF_PI, polar(wi) / _HALF_PI, polar(wo) / _HALF_PI,
            0.25 / (wi[:, 2] * wo[:, 2]))


def npf_eval(D, F, G, kd, ks, wi, wo):
    """The model of the module docstring at pairs above the horizon: ``(M, 3)``.

    Parameters
    ----------
    D, F, G : (n_D, 3), (n_F, 3), (n_G, 3) arrays
        The tables.
    kd, ks : (3,) arrays
    wi, wo : (M, 3) arrays
        Unit directions, ``z > 0``.
    """
    sh, ud, ui, uo, inv = npf_coordinates(wi, wo)
    spec = lookup(D, *lerp_index(sh, len(D))) * lookup(F, *lerp_index(ud, len(F)))
    spec *= lookup(G, *lerp_index(ui, len(G))) * lookup(G, *lerp_index(uo, len(G)))
    return kd[None, :] + ks[None, :] * spec * inv[:, None]


def d_normalisation(D, n_quad: int = 64):
    r""":math:`\int D(\theta_h)\cos\theta_h\,d\omega_h` of a ``(n_D, C)`` D table: ``(C,)``.

    With :math:`\theta = (\pi/2) s^2`, :math:`d\theta = \pi s\,ds`: midpoint rule in s with
    *n_quad* points per table interval (D is piecewise linear in s).
    """
    n = len(D)
    s = (np.arange(n_quad * (n - 1)) + 0.5) / (n_quad * (n - 1))
    th = _HALF_PI * s * s
    dv = lookup(np.asarray(D, float), *lerp_index(s, n))
    wq = 2.0 * np.pi * np.cos(th) * np.sin(th) * np.pi * s / s.size
    return wq @ dv


# ----------------------------------------------------------------------------- the model
class NPFModel(BRDFSource):
    """The non-parametric factor microfacet model (module docstring).

    Parameters
    ----------
    D, F, G : (n_D, 3), (n_F, 3), (n_G, 3) arrays
        Positive tables (D on the square-root warp of θh, F on θd, G on θ).
    kd, ks : (3,) arrays
        ≥ 0.
    name : str
    meta : dict, optional
        Fit diagnostics.

    Attributes
    ----------
    texel_count : int
        Table entries per channel, n_D + n_F + n_G.
    storage_8bit : str
        ``"log8"``: ``eval(..., quantize="log8")`` (or 8) evaluates the tables as stored at
        8 bits and kd, ks as float32; ``quantize="float32"`` (or 32) float32 tables.
    """

    isotropic = True
    reciprocal = True
    storage_8bit = STORAGE_8BIT

    def __init__(self, D, F, G, kd, ks, name: str = "npf fit", meta: dict | None = None):
        self.tables = tuple(np.asarray(t, dtype=np.float64) for t in (D, F, G))
        for label, t in zip("DFG", self.tables):
            if t.ndim != 2 or t.shape[1] != 3 or t.shape[0] < 2 or not np.all(np.isfinite(t) & (t > 0)):
                raise InputError(f"npf table {label} must be (n >= 2, 3), finite and > 0, got shape {t.shape}")
        self.kd, self.ks = (np.asarray(v, dtype=np.float64).reshape(3) for v in (kd, ks))
        if np.any(self.kd < 0) or np.any(self.ks < 0) or not np.all(np.isfinite(np.r_[self.kd, self.ks])):
            raise InputError(f"npf kd and ks must be finite and >= 0, got {self.kd}, {self.ks}")
        self.name = name
        self.meta = dict(meta or {})
        self._stored = {}

    @property
    def D(self):
        return self.tables[0]

    @property
    def F(self):
        return self.tables[1]

    @property
    def G(self):
        return self.tables[2]

    @property
    def texel_count(self) -> int:
        return int(sum(len(t) for t in self.tables))

    def storage_bytes(self, bits: int = 8) -> int:
        """Bytes of the stored model: 8 — log8 tables (1 byte an entry and channel) plus float32
        kd, ks and each table's per-channel log offset and span; 32 — float32 tables, kd, ks."""
        if int(bits) == 8:
            return self.texel_count * 3 + 4 * (6 + 2 * 3 * len(self.tables))
        if int(bits) == 32:
            return self.texel_count * 3 * 4 + 4 * 6
        raise InputError(f"npf storage is 8 (log8) or 32 (float32) bits, got {bits}")

    def stored(self, quantize):
        """``(D, F, G, kd, ks)`` as evaluated with *quantize* (None: as fitted)."""
        key = {None: None, 8: "log8", "log8": "log8", 32: "float32", "float32": "float32"}.get(quantize, "?")
        if key is None:
            return (*self.tables, self.kd, self.ks)
        if key == "?":
            raise InputError(f"npf quantize must be None, 'log8' (8) or 'float32' (32), got {quantize!r}")
        if key not in self._stored:
            f32 = [np.asarray(v, np.float32).astype(np.float64) for v in (self.kd, self.ks)]
            self._stored[key] = (*[_log8(t) if key == "log8" else np.asarray(t, np.float32).astype(np.float64)
                                   for t in self.tables], *f32)
        return self._stored[key]

    def eval(self, wi, wo, *, check: bool = True, quantize=None) -> np.ndarray:
        """The BRDF (``BRDFSource.eval``); *quantize*: the storage to evaluate (:meth:`stored`)."""
        parts = self.stored(quantize)
        return self._eval_above_horizon(lambda a, b: npf_eval(*parts, a, b), wi, wo, check)

    def _eval(self, wi, wo):
        return npf_eval(*self.tables, self.kd, self.ks, wi, wo)

    def info(self) -> dict:
        d = super().info()
        d.update({"bins": [len(t) for t in self.tables], "kd": self.kd.tolist(), "ks": self.ks.tolist(),
                  "storage_bytes": self.storage_bytes(8), "storage_8bit": self.storage_8bit})
        return d

    def save(self, path):
        """Write the tables, kd, ks and ``meta`` to an ``.npz`` file, atomically; returns the path."""
        savez_atomic(path, format=np.array(FORMAT), version=np.array(VERSION, dtype=np.int64),
                     D=self.D, F=self.F, G=self.G, kd=self.kd, ks=self.ks, name=np.array(self.name),
                     meta=np.array(json.dumps(to_jsonable(self.meta))))
        return path

    @classmethod
    def load(cls, path) -> "NPFModel":
        """Read a file written by :meth:`save` (FileFormatError when it is not one)."""
        z = load_npz(path)
        if "format" not in z or str(z["format"]) != FORMAT or int(z.get("version", -1)) != VERSION:
            raise FileFormatError(path, f"not a {FORMAT} version {VERSION} file")
        return cls(z["D"], z["F"], z["G"], z["kd"], z["ks"], str(z["name"]), json.loads(str(z["meta"])))


def _log8(table):
    """*table* ``(n, 3)`` as stored in log8: codes decoded with float32 offset and span."""
    codes, lo, span = encode_log8(table[:, None, :])
    lo, span = (np.asarray(v, np.float32).astype(np.float64) for v in (lo, span))
    return np.exp(lo[None, :] + span[None, :] * codes[:, 0, :] / 255.0)


# ----------------------------------------------------------------------------- options
@dataclass(frozen=True)
class NPFOptions:
    """Options of :func:`fit_bagher2016`.

    Attributes
    ----------
    d_bins, f_bins, g_bins : int
        Table entries (≥ 4 each; default :data:`BINS`).
    smooth : float
        Second-difference weight relative to Σ w (≥ 0; default :data:`SMOOTH`).
    weights : {"solid-angle", "uniform", "cosine"}
        Sample weights (:func:`brdfactor.factor.data.sample_weights`).
    max_iter : int
        Levenberg–Marquardt iterations of the polishing run.
    """

    d_bins: int = BINS
    f_bins: int = BINS
    g_bins: int = BINS
    smooth: float = SMOOTH
    weights: str = "solid-angle"
    max_iter: int = POLISH_ITER

    @classmethod
    def from_kwargs(cls, options: dict) -> "NPFOptions":
        """Validated options (InputError naming a bad or unknown option)."""
        names = [f.name for f in fields(cls)]
        bad = sorted(set(options) - set(names))
        if bad:
            raise InputError(f"npf fit: unknown option(s) {', '.join(bad)} (valid: {', '.join(names)})")
        o = cls(**options)
        for k in ("d_bins", "f_bins", "g_bins"):
            if int(getattr(o, k)) < 4:
                raise InputError(f"npf fit: {k} must be >= 4, got {getattr(o, k)}")
        if not float(o.smooth) >= 0:
            raise InputError(f"npf fit: smooth must be >= 0, got {o.smooth}")
        if o.weights not in _WEIGHTS:
            raise InputError(f"npf fit: weights must be one of {', '.join(_WEIGHTS)}, got {o.weights!r}")
        if int(o.max_iter) < 1:
            raise InputError(f"npf fit: max_iter must be >= 1, got {o.max_iter}")
        return o

    @property
    def sizes(self) -> tuple:
        return int(self.d_bins), int(self.f_bins), int(self.g_bins)


# ----------------------------------------------------------------------------- the objective
class ChannelObjective:
    r"""One channel's objective :math:`E_c` (module docstring) over
    :math:`x = (\log D, \log F, \log G, \log k_d)` and its Gauss–Newton normal equations.

    Parameters
    ----------
    taps : tuple of 4 ``(j, t)``
        Interpolation taps (:func:`lerp_index`) of the D, F, G(θi), G(θo) lookups, ``(M,)`` each.
    inv4cc : (M,) array
        :math:`1/(4\cos\theta_i\cos\theta_o)`.
    f, weight : (M,) arrays
        Reference values (> 0) and sample weights (> 0) of the channel.
    sizes : (n_D, n_F, n_G)
    smooth : float

    Notes
    -----
    Residuals :math:`r_n = \sqrt{w_n}(\log(\hat f_n + \varepsilon) - \log(f_n + \varepsilon))`,
    :math:`\hat f = e^{x_{kd}} + \mathrm{inv4cc}\cdot D F G_i G_o` (the scale ks is in D until
    the fit ends). The penalty is :math:`x^T P x`, P the second-difference rows plus two gauge
    rows :math:`\sqrt{\sum w}\,\overline{\log F}` and :math:`\sqrt{\sum w}\,\overline{\log G}`
    (the data term does not change along the scale exchanges D ↔ F, D ↔ G, nor does the
    smoothness term: they only pick one of the equivalent minima).
    """

    def __init__(self, taps, inv4cc, f, weight, sizes, smooth):
        self.taps, self.inv = taps, inv4cc
        self.sizes = tuple(int(n) for n in sizes)
        self.eps = EPS_REL * float(np.median(f))
        self.logf = np.log(f + self.eps)
        self.sw = np.sqrt(weight)
        self.total_weight = float(np.sum(weight))
        self.smooth = float(smooth)
        nd, nf, ng = self.sizes
        self.size = nd + nf + ng + 1
        self.kd_floor = KD_FLOOR_REL * self.eps
        # the table (offset, size) of each lookup: D, F, G(θi), G(θo)
        self.blocks = ((0, nd), (nd, nf), (nd + nf, ng), (nd + nf, ng))
        self.penalty = _penalty(self.sizes, self.smooth * self.total_weight, self.total_weight)

    def subset(self, rows) -> "ChannelObjective":
        """The same objective on *rows* only (weights as given)."""
        taps = tuple((j[rows], t[rows]) for j, t in self.taps)
        ob = ChannelObjective(taps, self.inv[rows], np.exp(self.logf[rows]) - self.eps, self.sw[rows] ** 2,
                              self.sizes, self.smooth)
        ob.eps, ob.logf, ob.kd_floor = self.eps, self.logf[rows], self.kd_floor
        return ob

    def split(self, x):
        """``(D, F, G, kd)`` of *x*."""
        nd, nf, ng = self.sizes
        t = np.exp(np.clip(x[:-1], -300.0, 300.0))
        return t[:nd], t[nd:nd + nf], t[nd + nf:], float(np.exp(min(x[-1], 300.0)))

    def model(self, x):
        """``(f̂ (M,), spec (M,), lookups (4, M))`` at *x*."""
        D, F, G, kd = self.split(x)
        vals = np.array([(1.0 - t) * tab[j] + t * tab[j + 1] for (j, t), tab in zip(self.taps, (D, F, G, G))])
        spec = self.inv * np.prod(vals, axis=0)
        return kd + spec, spec, vals

    def cost(self, x) -> float:
        """:math:`E_c(x)`."""
        r = self.sw * (np.log(self.model(x)[0] + self.eps) - self.logf)
        return float(r @ r + x @ self.penalty @ x)

    def data_rms(self, x) -> float:
        r"""The weighted log RMSE of the data term alone, :math:`\sqrt{\sum r^2 / \sum w}`."""
        r = self.sw * (np.log(self.model(x)[0] + self.eps) - self.logf)
        return float(np.sqrt(r @ r / self.total_weight))

    def normal(self, x):
        """``(H, g)``: :math:`J^TJ + P` and :math:`J^Tr + Px` at *x* (the cost's half-gradient g)."""
        fh, spec, vals = self.model(x)
        D, F, G, kd = self.split(x)
        a = self.sw / (fh + self.eps)
        r = self.sw * (np.log(fh + self.eps) - self.logf)
        coef = []
        for (j, t), tab, v in zip(self.taps, (D, F, G, G), vals):
            c = a * np.divide(spec, v, out=np.zeros_like(spec), where=v > 0)  # d f̂ / d lookup
            coef.append((c * (1.0 - t) * tab[j], c * t * tab[j + 1]))
        h, g = gram(self.taps, self.blocks, coef, a * kd, r)
        return h + self.penalty, g + self.penalty @ x

    def linear_start(self, kd0: float) -> np.ndarray:
        r"""The log tables of least weighted :math:`\sum (\sum \ell\text{-taps} \cdot \log T
        - \log((f - k_d^0)/\mathrm{inv4cc}))^2` + penalty (log-linear interpolation), rows
        weighted by the specular fraction :math:`((f - k_d^0)/f)^2`; kd = *kd0*."""
        f = np.exp(self.logf) - self.eps
        frac = np.clip((f - kd0) / f, 0.05, 1.0)
        y = np.log(frac * f / self.inv)
        sw = self.sw * frac
        h, g = gram(self.taps, self.blocks, [(sw * (1.0 - t), sw * t) for _, t in self.taps], np.zeros_like(sw),
                    sw * y)
        h, g = (h + self.penalty)[:-1, :-1], g[:-1]
        h[np.diag_indices_from(h)] += 1e-9 * np.trace(h) / len(h)
        x0 = np.zeros(self.size)
        x0[-1] = np.log(max(kd0, self.kd_floor))
        with blas_threads(1):
            x0[:-1] = cho_solve(cho_factor(h), g)
        return x0


def gram(taps, blocks, coef, q, r):
    r"""``(J^T J, J^T r)`` of a Jacobian whose row n has the entries ``coef[k][0][n]``,
    ``coef[k][1][n]`` at columns ``o_k + j_k[n]``, ``o_k + j_k[n] + 1`` of each lookup k
    (``taps[k] = (j_k, t_k)``, ``blocks[k] = (o_k, n_k)``; lookups may share a table) and
    ``q[n]`` in the last column: accumulated by ``np.bincount`` per pair of lookups.
    """
    size = max(o + n for o, n in blocks) + 1
    h, g = np.zeros((size, size)), np.zeros(size)
    for a, ((ja, _), (oa, na), ca) in enumerate(zip(taps, blocks, coef)):
        for sa in (0, 1):
            g[oa + sa:oa + sa + na - 1] += np.bincount(ja, ca[sa] * r, na - 1)
            qa = np.bincount(ja, ca[sa] * q, na - 1)
            h[oa + sa:oa + sa + na - 1, -1] += qa
            h[-1, oa + sa:oa + sa + na - 1] += qa
        for b, ((jb, _), (ob, nb), cb) in enumerate(zip(taps, blocks, coef)):
            if b < a:
                continue
            key = ja * (nb - 1) + jb
            blk = np.zeros((na, nb))
            for sa in (0, 1):
                for sb in (0, 1):
                    blk[sa:sa + na - 1, sb:sb + nb - 1] += np.bincount(
                        key, ca[sa] * cb[sb], (na - 1) * (nb - 1)).reshape(na - 1, nb - 1)
            h[oa:oa + na, ob:ob + nb] += blk
            if b != a:
                h[ob:ob + nb, oa:oa + na] += blk.T
    h[-1, -1] += q @ q
    g[-1] += q @ r
    return h, g


def _penalty(sizes, mu, gauge):
    """:math:`P = R^T R`: second differences of each log table (weight *mu*) and the gauge rows
    (weight *gauge*) on the means of log F and log G; ``(P, P)`` with a zero kd row."""
    total = sum(sizes) + 1
    out = np.zeros((total, total))
    s = 0
    for k, n in enumerate(sizes):
        l2 = np.diff(np.eye(n), 2, axis=0)
        out[s:s + n, s:s + n] += mu * (l2.T @ l2)
        if k > 0:
            out[s:s + n, s:s + n] += gauge / n ** 2
        s += n
    return out


# ----------------------------------------------------------------------------- the solver
def levenberg_marquardt(ob: ChannelObjective, x0, max_iter: int):
    r"""Minimise :meth:`ChannelObjective.cost` from *x0*; log kd kept ≥ log of ``ob.kd_floor``.

    Marquardt's scaled damping :math:`(H + \lambda\,\mathrm{diag}\,H)\,\delta = -g`, λ updated
    from the gain ratio ρ of actual to predicted decrease (Nielsen 1999: λ × max(1/3,
    1 − (2ρ − 1)³) on success, × ν, ν doubling, on failure). Stops after *max_iter*
    iterations, when an accepted step lowers the cost by less than :data:`FTOL` of it, or when
    no step of λ ≤ 1e10 lowers it. Returns ``(x, info)``, ``info`` with ``iterations``,
    ``cost``, ``converged``.
    """
    lo = np.log(ob.kd_floor)
    x = x0.copy()
    x[-1] = max(x[-1], lo)
    cost, lam, nu, it, converged = ob.cost(x), 1e-3, 2.0, 0, False
    with blas_threads(1):
        while it < max_iter and not converged:
            it += 1
            h, g = ob.normal(x)
            d = np.maximum(np.diag(h), 1e-12 * max(float(np.max(np.diag(h))), 1e-300))
            while True:
                try:
                    step = -cho_solve(cho_factor(h + lam * np.diag(d)), g)
                except LinAlgError:
                    step = None
                if step is not None:
                    xn = x + step
                    xn[-1] = max(xn[-1], lo)
                    cn = ob.cost(xn)
                    pred = -(2.0 * g @ step + step @ h @ step)
                    if cn < cost:
                        rho = (cost - cn) / pred if pred > 0 else 0.0
                        converged = cost - cn <= FTOL * cost
                        x, cost = xn, cn
                        lam, nu = max(lam * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), 1e-12), 2.0
                        break
                lam, nu = lam * nu, nu * 2.0
                if lam > 1e10:
                    return x, {"iterations": it, "cost": cost, "converged": True}
    return x, {"iterations": it, "cost": cost, "converged": converged}


def _fit_channel(ob: ChannelObjective, seed: int, max_iter: int):
    """Screen the starts on a seeded subset, polish the best on all rows: ``(x, diagnostics)``."""
    f = np.exp(ob.logf) - ob.eps
    m = len(f)
    rows = np.sort(np.random.default_rng([int(seed), 0x9F1]).choice(m, SCREEN_ROWS, replace=False)) \
        if m > SCREEN_ROWS else np.arange(m)
    small = ob.subset(rows)
    starts = [("kd=0.8 q%g" % KD_QUANTILE, 0.8 * float(np.quantile(f, KD_QUANTILE))), ("kd=0", 0.0)]
    screened = []
    for label, kd0 in starts:
        x, info = levenberg_marquardt(small, small.linear_start(kd0), SCREEN_ITER)
        screened.append({"start": label, "kd0": kd0, "screen_cost": info["cost"] / small.total_weight,
                         "screen_iterations": info["iterations"], "x": x})
    best = min(screened, key=lambda s: s["screen_cost"])
    x, info = levenberg_marquardt(ob, best["x"], max_iter)
    diag = {"selected": best["start"], "iterations": info["iterations"], "converged": bool(info["converged"]),
            "cost": info["cost"], "log_rmse": ob.data_rms(x), "eps": ob.eps,
            "starts": [{k: v for k, v in s.items() if k != "x"} for s in screened]}
    return x, diag


def normalise(D, F, G):
    r"""The gauge of the module docstring: ``(D', F', G', ks)`` with :math:`G'(0) = F'(0) = 1`,
    :math:`\int D'\cos\theta_h\,d\omega_h = 1` and :math:`D F G G = k_s D' F' G' G'` (per channel)."""
    g0, f0 = G[0].copy(), F[0].copy()
    D = D * f0 * g0 * g0
    norm = d_normalisation(D)
    return D / norm, F / f0, G / g0, norm


# ----------------------------------------------------------------------------- the fit
def _fit_data(src, samples, seed, weights, progress):
    """The fit's rows ``(wi, wo, f, valid, w)`` and where they came from (``origin``,
    ``samples``, ``fitted_rows``, ``weights``)."""
    measured = getattr(src, "measured", False) and getattr(src, "sample_fit", True)
    if samples is None and not (measured and src.samples() is not None):
        samples = DEFAULT_PAIRS
    ss, origin = gather(src, samples, seed, progress)
    if len(ss) == 0:
        raise FitError(f"{src.name}: the sample set is empty")
    w, how = sample_weights(weights, ss, origin)
    wi, wo, f = (np.asarray(a, float) for a in (ss.wi, ss.wo, ss.f))
    valid = np.asarray(ss.valid, bool) & np.isfinite(f) & (f > 0)
    rows = np.flatnonzero(valid.any(axis=1) & (w > 0) & (wi[:, 2] > 0) & (wo[:, 2] > 0))
    if rows.size > MAX_ROWS:
        rows = np.sort(np.random.default_rng([int(seed), 0x6A2]).choice(rows, MAX_ROWS, replace=False))
    for c in range(3):
        if not valid[rows, c].any():
            raise FitError(f"{src.name}: channel {'RGB'[c]} has no valid value to fit")
    data = (wi[rows], wo[rows], f[rows], valid[rows], w[rows])
    return data, {"origin": origin, "samples": len(ss), "fitted_rows": int(rows.size), "weights": how}


def require_isotropic(src):
    """InputError unless *src* is isotropic (the model depends on θh, θd, θi, θo only)."""
    if not getattr(src, "isotropic", True):
        raise InputError(f"npf (Bagher et al. 2016) fits isotropic BRDFs only: {src.name!r} is anisotropic "
                         "(isotropic=False), and a model of θh, θd, θi, θo cannot represent its φ dependence")


def fit_bagher2016(source, *, seed: int = 0, samples=None, progress: bool = False, **options) -> NPFModel:
    r"""Fit the non-parametric factor microfacet model to an isotropic *source* (module docstring).

    Parameters
    ----------
    source : BRDFSource
        Isotropic (an anisotropic source raises InputError).
    seed : int
        Seeds the pairs and the screening subset: same seed, same model.
    samples : None, int or SampleSet
        The fit data: None — the measurements of a measured source (at most :data:`MAX_ROWS`,
        a seeded subset), else :data:`DEFAULT_PAIRS` random pairs; an int — that many random
        pairs uniform in solid angle (seed ``[seed, 1]``); a SampleSet.
    progress : bool
        A progress bar while the source is evaluated.
    **options
        Fields of :class:`NPFOptions` (``d_bins``, ``f_bins``, ``g_bins``, ``smooth``,
        ``weights``, ``max_iter``).

    Returns
    -------
    NPFModel
        ``meta``: ``params`` (kd, ks, bins), ``objective`` (kind, ``log_rmse`` — the mean over
        channels of the weighted data log RMSE on the fitted rows —, per-channel diagnostics),
        ``options``, ``data``, ``storage_bytes``, ``fit_time_s``.
    """
    src = require_source(source, "fit_bagher2016")
    opts = NPFOptions.from_kwargs(options)
    require_isotropic(src)
    t0 = time.perf_counter()
    (wi, wo, f, valid, w), info = _fit_data(src, samples, seed, opts.weights, progress)
    sh, ud, ui, uo, inv = npf_coordinates(wi, wo)
    taps = [lerp_index(u, n) for u, n in zip((sh, ud, ui, uo), opts.sizes + (opts.g_bins,))]
    tables, kd, channels = [[], [], []], np.zeros(3), []
    for c in range(3):
        rows = valid[:, c]
        ob = ChannelObjective(tuple((j[rows], t[rows]) for j, t in taps), inv[rows], f[rows, c], w[rows],
                              opts.sizes, opts.smooth)
        x, diag = _fit_channel(ob, seed, int(opts.max_iter))
        D, F, G, kd[c] = ob.split(x)
        for tab, v in zip(tables, (D, F, G)):
            tab.append(v)
        channels.append(diag)
    D, F, G, ks = normalise(*(np.stack(t, axis=1) for t in tables))
    meta = {"fit": "bagher2016", "reference": REFERENCE, "options": asdict(opts),
            "params": {"kd": kd.tolist(), "ks": ks.tolist(), "bins": list(opts.sizes)},
            "objective": {"kind": "per channel: sum_n w_n (log(f_model + eps) - log(f + eps))^2 + smooth * sum w "
                                  "* sum (second differences of the log tables)^2 (Levenberg-Marquardt, "
                                  "sparse analytic Jacobian)",
                          "log_rmse": float(np.mean([d["log_rmse"] for d in channels])), "channels": channels},
            "data": info}
    model = NPFModel(D, F, G, kd, ks, f"npf fit of {src.name}", meta)
    model.meta["storage_bytes"] = model.storage_bytes(8)
    model.meta["fit_time_s"] = time.perf_counter() - t0
    return model


__all__ = ["NPFModel", "NPFOptions", "ChannelObjective", "fit_bagher2016", "npf_eval", "npf_coordinates",
           "d_normalisation", "normalise", "REFERENCE", "BINS", "DEFAULT_PAIRS"]
