r"""The data of a fit: gathering samples, weighting them, masking invalid values.

Samples
-------
* measured sources (``source.measured`` with ``source.samples()``): the measurements
  themselves, not resampled. For an *isotropic* measured source each measurement
  is rotated about the normal by a seeded random angle (the value is unchanged by
  isotropy); sets smaller than :data:`ROTATE_ROWS` rows are repeated with
  independent rotations (up to 64 copies, weights divided by the copy count) so
  the maps see the rotational symmetry — a MERL grid (φh = 0 only) would otherwise
  leave q known on one line. ``rotate=False`` turns this off.
* analytic sources, measured sources whose ``eval`` stands for a denser measurement
  than their listed points (``source.sample_fit`` False: RGL), or ``samples=N``: N
  pairs of directions, each uniform in solid angle on the hemisphere
  (``directions.sample_pairs(N, "uniform", seed)``), or with ``pairs="mixed"`` a share
  of them concentrated about the specular direction
  (:func:`~brdfactor.directions.sampling.sample_mixed_pairs`: sharp highlights get
  samples), evaluated from the source; default
  :data:`~brdfactor.factor.config.DEFAULT_SAMPLES`. A
  :class:`~brdfactor.base.source.SampleSet` may also be passed as the samples (it is
  then treated like measurements, rotated if the source is isotropic), or as the
  source itself (a bare set: validated by cross-validation only).

Weights (per sample, normalised to mean 1)
------------------------------------------
``uniform``      1 (the paper);
``solid-angle``  ``SampleSet.weight`` when the data give one; for random pairs
                 ``p_uniform / p_pairs`` (exact: 1 for uniform pairs); otherwise an estimate
                 ∝ r₈⁴, r₈ the distance to the 8th nearest other sample in the
                 (ωi, ωo) ∈ R⁶ embedding (the local 4-D cell volume);
``cosine``       cosθi·cosθo (the weight a rendered pixel gives the error).

Invalid values (zero, negative, NaN, or ``SampleSet.valid`` False) are masked per
channel (``invalid="mask"``, the default: weight 0 in that channel only) or, with
``invalid="floor"``, replaced by :data:`FLOOR_REL` × the channel's median valid value.
``invalid="dark"`` masks them too, except a zero beside a positive channel of the same pair
inside a dark region (most of its nearest pairs zero in that channel too, :data:`DARK_QUORUM`;
scattered zeros among small positive values are clipped noise, and stay masked): that is taken
for a measured dark value (a coloured highlight whose other channels were clipped at 0 in the
conversion to RGB: RGL's chm_mint has red = 0 within 5° of the specular peak, 9 % of mixed
pairs) and fitted as :data:`DARK_REL` × the pair's brightest channel. Masked, those zeros leave
the red texels of that highlight to smoothness alone: the `fit --auto` model's red is 50 × the
source's cos-weighted mean within θh < 10° and the sphere comes out pink. Measured with
``fit --auto`` (``brdfactor batch``, 256² sphere under three lights, each against ``mask``):
chm_mint 25.4 → 33.1 dB (and against the exact BRDF under venice_sunset, both by Monte Carlo,
48² sphere: 13.0 → 34.7 dB), malachite 29.5 → 30.6, irid_flake 31.9 → 30.1, the other four RGL
materials within ±0.25 dB; validation log RMSE (over the positive values only) +0.00 to +0.03. On Neural-BRDF
black-obsidian, whose network clamps dark channels to 0 over large regions, 46.7 → 36.1 dB:
so ``mask`` stays the default. Rows invalid in every channel are dropped before the fit (they
carry no data); :attr:`FitData.counts` counts NaN, negative and zero values and the total (and
``dark``: the zeros fitted as dark).
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..base.source import SCATTERED_MAX, BRDFSource, SampleSet, eval_chunked
from ..directions.sampling import sample_mixed_pairs, sample_pairs
from ..errors import FitError, InputError
from .config import DEFAULT_SAMPLES, FitConfig
from .system import Samples

#: floor of ``invalid="floor"``, relative to the channel's median valid value
FLOOR_REL = 1e-3
#: ``invalid="dark"``: a zero beside a positive channel is fitted as this × the pair's brightest
#: channel (1 %: invisible next to it, and near the values beside the zeros: a smooth target for the
#: log-space fit; 10⁻³ cost chm_mint 0.08 more held-out log RMSE, 3·10⁻² a dB of sphere PSNR)
DARK_REL = 1e-2
#: ... when at least this share of its DARK_NEIGHBOURS nearest pairs are zero in that channel too:
#: a dark region, not clipped noise amid small positive values (RGL malachite's red: 10–40 % zeros
#: at θh 5–40° among positive reds of their level; fitted dark too, they conflicted with those and
#: a pqpd+hd fit's red peak overshot 5–15 ×)
DARK_QUORUM, DARK_NEIGHBOURS = 0.75, 8
#: isotropic measured sets are repeated with rotations up to this many rows
ROTATE_ROWS = 20_000


class SampleSource(BRDFSource):
    """A bare :class:`SampleSet` as a measured source (no evaluation away from it)."""

    measured = True
    isotropic = False

    def __init__(self, ss: SampleSet, name: str = "samples"):
        self._ss = ss
        self.name = name

    def samples(self):
        return self._ss

    def _eval(self, wi, wo):
        raise InputError(f"{self.name}: a bare sample set cannot be evaluated at new directions")


@dataclass
class FitData:
    """The rows of a fit and what was done to get them.

    Attributes
    ----------
    samples : Samples
        The rows of the linear system (log values, per-channel weights, groups).
    origin : {"measurements", "random pairs", "given"}
    n_samples : int
        Samples gathered (before dropped rows and rotated copies).
    counts : dict
        Invalid-value counts (module docstring).
    weights_how : str
    copies : int
        Rotated copies of each row (1: none).
    scattered : bool
        Few scattered measurements (validated on held-out samples, not fresh pairs).
    """

    samples: Samples
    origin: str
    n_samples: int
    counts: dict
    weights_how: str
    copies: int
    scattered: bool


def gather(src, samples, seed: int, progress: bool, pairs: str | None = None):
    """The fit's samples: ``(SampleSet, origin)`` ("measurements" | "random pairs" | "given");
    random pairs are drawn by *pairs* (``"uniform"`` (None) or ``"mixed"``, module docstring)."""
    if isinstance(samples, SampleSet):
        return samples, "given"
    if samples is None and getattr(src, "measured", False) and getattr(src, "sample_fit", True):
        s = src.samples()
        if s is not None:
            return s, "measurements"
    n = DEFAULT_SAMPLES if samples is None else int(samples)
    if n <= 0:
        raise FitError(f"samples must be a positive count, got {samples}")
    wi, wo, weight = draw_pairs(n, pairs, np.random.default_rng([int(seed), 1]))
    f = eval_chunked(src, wi, wo, progress)
    return SampleSet(wi, wo, f, weight=weight), "random pairs"


def draw_pairs(n: int, pairs: str, rng):
    """``(wi, wo, weight)``: *n* random pairs by *pairs* and their solid-angle weights
    (1 for uniform pairs; ``p_uniform / p_mixture`` for mixed ones)."""
    if pairs == "mixed":
        return sample_mixed_pairs(n, rng)
    wi, wo = sample_pairs(n, "uniform", rng)
    return wi, wo, np.ones(n)


def _solid_angle_estimate(wi, wo):
    x = np.hstack([wi, wo])
    k = min(9, x.shape[0])
    from scipy.spatial import cKDTree  # lazily: scipy.spatial costs 0.15 s to import

    d, _ = cKDTree(x).query(x, k=k)
    r = d[:, -1]
    r = np.where(r > 0, r, np.median(r[r > 0]) if np.any(r > 0) else 1.0)
    return r ** 4


def sample_weights(kind: str, ss: SampleSet, origin: str):
    """Per-sample weights of *kind* (module docstring), mean 1 over the non-zero ones;
    returns ``(w (N,), how)``."""
    n = len(ss)
    if kind == "uniform":
        w, how = np.ones(n), "uniform"
    elif kind == "solid-angle":
        if origin == "random pairs":  # p_uniform / p_pairs: 1 for uniform pairs
            w = np.ones(n) if ss.weight is None else np.asarray(ss.weight, dtype=np.float64)
            how = "uniform pairs (exact)" if np.all(w == 1) else "the pairs' density (exact)"
        elif ss.weight is not None:
            w, how = np.asarray(ss.weight, dtype=np.float64), "data"
        else:
            w, how = _solid_angle_estimate(ss.wi, ss.wo), "8-NN estimate"
    else:  # "cosine" (FitConfig validated the name)
        w = np.clip(ss.wi[:, 2], 0, 1) * np.clip(ss.wo[:, 2], 0, 1)
        how = "cos_i cos_o"
    w = np.where(np.isfinite(w) & (w > 0), w, 0.0)
    if w.sum() <= 0:
        raise FitError(f"{kind} weights are zero for every sample")
    return w * (np.count_nonzero(w) / w.sum()), how


def rotate_pairs(wi, wo, copies: int, rng):
    """*copies* copies of the pairs, each rotated about the normal by a random angle."""
    n = wi.shape[0]
    phi = rng.random(n * copies) * 2 * np.pi
    m = phi.shape[0]
    out = [np.empty((m, 3)), np.empty((m, 3))]
    trig = [None, None]
    step = 1 << 15

    def rot(k):
        # cos (k = 0) and sin (k = 1) on one thread each, then wi (0) and wo (1);
        # elementwise, in cache-sized blocks: the same numbers on any thread
        trig[k] = (np.cos if k == 0 else np.sin)(phi)
        return k

    def apply(k):
        v = (wi, wo)[k]
        if copies > 1:
            v = np.tile(v, (copies, 1))
        c, s = trig
        o = out[k]
        t = np.empty(step)
        for a in range(0, m, step):
            b = min(a + step, m)
            x, y = v[a:b, 0], v[a:b, 1]
            tt = t[:b - a]
            np.multiply(c[a:b], x, out=o[a:b, 0])
            np.multiply(s[a:b], y, out=tt)
            o[a:b, 0] -= tt
            np.multiply(s[a:b], x, out=o[a:b, 1])
            np.multiply(c[a:b], y, out=tt)
            o[a:b, 1] += tt
            o[a:b, 2] = v[a:b, 2]
        return k

    if m < 4 * step:
        for k in (0, 1):
            rot(k)
        for k in (0, 1):
            apply(k)
    else:  # numpy's loops release the GIL: two threads, fixed work each
        with ThreadPoolExecutor(2) as ex:
            list(ex.map(rot, (0, 1)))
            list(ex.map(apply, (0, 1)))
    return out[0], out[1]


def _invalid_counts(f, valid) -> dict:
    return {"samples": int(f.shape[0]), "nan": int(np.count_nonzero(~np.isfinite(f))),
            "negative": int(np.count_nonzero(f < 0)), "zero": int(np.count_nonzero(f == 0)),
            "invalid_total": int(np.count_nonzero(~valid)),
            "invalid_per_channel": [int(valid.shape[0] - np.count_nonzero(valid[:, ch]))
                                    for ch in range(valid.shape[1])]}


def _floor_invalid(name, f, valid, counts):
    """``invalid="floor"``: invalid values -> FLOOR_REL × the channel's median valid value."""
    floor = np.array([FLOOR_REL * np.median(f[valid[:, ch], ch]) if valid[:, ch].any() else np.nan
                      for ch in range(3)])
    if np.isnan(floor).any():
        raise FitError(f"{name}: channel {'RGB'[int(np.flatnonzero(np.isnan(floor))[0])]} "
                       "has no valid value to set a floor from")
    counts["floored"] = counts["invalid_total"]
    counts["floor"] = floor.tolist()
    return np.where(valid, f, floor), np.ones_like(valid)


def _dark_zeros(ss, f, valid, counts):
    """``invalid="dark"``: a zero beside a valid channel of its pair, in a dark region (at least
    :data:`DARK_QUORUM` of its :data:`DARK_NEIGHBOURS` nearest pairs in the (ωi, ωo) embedding
    are zero in that channel too) -> DARK_REL × the pair's brightest valid channel (module
    docstring); everything else as masked (readers mark missing values NaN or negative, as
    MERL's -1)."""
    top = np.where(valid, f, 0.0).max(axis=1)
    dark = (f == 0) & (top[:, None] > 0)
    if dark.any() and len(f) > DARK_NEIGHBOURS:
        from scipy.spatial import cKDTree  # lazily: scipy.spatial costs 0.15 s to import

        x = np.concatenate([np.asarray(ss.wi, dtype=np.float64), np.asarray(ss.wo, dtype=np.float64)], axis=1)
        tree = cKDTree(x)
        for ch in range(f.shape[1]):
            rows = np.flatnonzero(dark[:, ch])
            if rows.size:
                _, nb = tree.query(x[rows], k=DARK_NEIGHBOURS + 1)
                lone = np.mean(f[nb[:, 1:], ch] == 0, axis=1) < DARK_QUORUM
                dark[rows[lone], ch] = False
    counts["dark"] = int(np.count_nonzero(dark))
    return np.where(dark, DARK_REL * top[:, None], f), valid | dark


def _values(name, ss, invalid):
    """Values, validity mask and counts of *ss*, invalid values floored or masked."""
    f = np.asarray(ss.f, dtype=np.float64)
    valid = np.asarray(ss.valid, dtype=bool) & np.isfinite(f) & (f > 0)
    counts = _invalid_counts(f, valid)
    dropped = int(getattr(ss, "meta", {}).get("below_horizon_dropped", 0))
    if dropped:  # empty rows below the horizon, dropped by the reader
        counts["below_horizon_dropped"] = dropped
    if not valid.any():
        raise FitError(f"{name}: no valid sample (all {len(ss)} values are zero, negative or NaN)")
    if invalid == "floor":
        f, valid = _floor_invalid(name, f, valid, counts)
    elif invalid == "dark":
        f, valid = _dark_zeros(ss, f, valid, counts)
    for ch in range(3):
        if not valid[:, ch].any():
            raise FitError(f"{name}: channel {'RGB'[ch]} has no valid value "
                           f"(all zero, negative or NaN); use invalid='floor'")
    return f, valid, counts


def prepare(src, samples, config: FitConfig, progress: bool = True) -> FitData:
    """Gather, validate and weight the samples of a fit of *src*; rotate isotropic
    measured ones (module docstring). *samples* is a :class:`SampleSet` or None
    (then ``config.samples`` decides)."""
    ss, origin = gather(src, config.samples if samples is None else samples, config.seed, progress, config.pairs)
    n_meas = len(ss)
    if n_meas == 0:
        raise FitError(f"{src.name}: the sample set is empty")
    f, valid, counts = _values(src.name, ss, config.invalid)
    w, w_how = sample_weights(config.weights, ss, origin)
    wi, wo = np.asarray(ss.wi, dtype=np.float64), np.asarray(ss.wo, dtype=np.float64)
    group = np.arange(n_meas)
    # rows with no valid channel carry nothing (counted above); column by column
    # (reductions over the 3-wide row axis are slow)
    use = np.logical_or.reduce([valid[:, ch] for ch in range(valid.shape[1])]) & (w > 0)
    if not use.all():
        keep = np.flatnonzero(use)
        wi, wo, f, valid, w, group = (np.take(a, keep, axis=0) for a in (wi, wo, f, valid, w, group))
        del keep
    if not all(valid[:, ch].any() for ch in range(valid.shape[1])):
        raise FitError(f"{src.name}: every valid value has zero weight under weights={config.weights!r}")
    copies = 1
    if config.rotate and origin != "random pairs" and getattr(src, "isotropic", False):
        copies = int(min(64, max(1, -(-ROTATE_ROWS // len(wi)))))
        wi, wo = rotate_pairs(wi, wo, copies, np.random.default_rng([int(config.seed), 2]))
        if copies > 1:
            f, valid, w, group = (np.tile(f, (copies, 1)), np.tile(valid, (copies, 1)),
                                  np.tile(w, copies) / copies, np.tile(group, copies))
    b = np.log(np.where(valid, f, 1.0))
    c = w[:, None] * valid
    scattered = origin != "random pairs" and n_meas < SCATTERED_MAX
    return FitData(Samples(wi, wo, b, c, group), origin, n_meas, counts, w_how, copies, scattered)
