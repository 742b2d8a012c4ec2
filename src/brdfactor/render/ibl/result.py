r"""Running sums of Monte Carlo estimates, and the result of an IBL integration.

From :math:`n` independent estimates :math:`Y_k` of a pixel the image holds their mean
:math:`\bar Y` and its standard error

.. math:: \hat\sigma_{\bar Y} = \sqrt{\frac{1}{n(n-1)}\Big(\sum_k Y_k^2 - n\bar Y^2\Big)} .

Two noise levels summarise an image (covered pixels :math:`p`, channels :math:`c`,
:math:`\mu` the mean radiance over them):

``noise``            :math:`\sqrt{\operatorname{mean}_{p,c}\hat\sigma_{pc}^2}\,/\,\mu`, the
                     relative RMS noise of a pixel: the level a viewer sees;
``mean_rel_stderr``  :math:`\sqrt{\sum_p \hat\sigma_{\bar c, p}^2}\,/\,(N_p\,\mu)`, the relative
                     standard error of the image's mean; :math:`\hat\sigma_{\bar c, p}` is the
                     standard error of the pixel's channel mean, estimated from the channel
                     means of its samples (the channels of one sample are correlated, the
                     pixels independent).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _stderr(s, s2, n):
    mean = s / n
    var = np.maximum(s2 - n * mean * mean, 0.0) / np.maximum(n - 1, 1)
    return mean, np.sqrt(var / n)


class Sums:
    """Per-point sums of estimates ``s (M, 3)``, of their squares ``s2 (M, 3)``, of the
    squares of their channel means ``s2_gray (M,)``, and counts ``n (M,)``."""

    def __init__(self, m: int):
        self.s = np.zeros((m, 3))
        self.s2 = np.zeros((m, 3))
        self.s2_gray = np.zeros(m)
        self.n = np.zeros(m, dtype=np.int64)

    def add(self, rows, y: np.ndarray) -> None:
        """Add the estimates ``y (len(rows), k, 3)``, *k* per point of *rows*."""
        gray = y.mean(axis=2)
        self.s[rows] += y.sum(axis=1)
        self.s2[rows] += (y * y).sum(axis=1)
        self.s2_gray[rows] += (gray * gray).sum(axis=1)
        self.n[rows] += y.shape[1]

    def mean_and_stderr(self):
        """Mean ``(M, 3)``, its standard error ``(M, 3)`` and the standard error of the
        channel mean ``(M,)`` (module docstring)."""
        n = np.maximum(self.n, 1).astype(np.float64)
        mean, err = _stderr(self.s, self.s2, n[:, None])
        return mean, err, _stderr(self.s.mean(axis=1), self.s2_gray, n)[1]


def noise_levels(mean: np.ndarray, stderr: np.ndarray, stderr_gray: np.ndarray) -> tuple:
    """``(noise, mean_rel_stderr)`` of the covered pixels' ``mean``, ``stderr`` ``(M, 3)`` and
    channel-mean standard error ``stderr_gray (M,)`` (module docstring); ``(0, 0)`` for a
    black or empty image."""
    mu = float(mean.mean()) if mean.size else 0.0
    if not mu > 0:
        return 0.0, 0.0
    return (float(np.sqrt(np.mean(stderr * stderr))) / mu,
            float(np.sqrt(np.sum(stderr_gray * stderr_gray))) / (stderr_gray.size * mu))


@dataclass
class IBLResult:
    """An image-based lighting reference image.

    Attributes
    ----------
    radiance : (H, W, 3) float64
        Mean reflected radiance (linear; 0 on the background and back-facing pixels).
    stderr : (H, W, 3) float64
        Its per-pixel standard error.
    stderr_gray : (H, W) float64
        The standard error of each pixel's channel mean (for sums over channels).
    mask : (H, W) bool
        The pixels integrated (covered and front-facing).
    spp : int
        Estimates per pixel.
    evaluations : int
        BRDF evaluations per pixel (``2 spp`` with MIS).
    time_s : float
        Wall-clock seconds.
    sampler : str
    seed : int
    noise : float
        Relative RMS pixel noise (module docstring).
    mean_rel_stderr : float
        Relative standard error of the mean image.
    """

    radiance: np.ndarray
    stderr: np.ndarray
    stderr_gray: np.ndarray
    mask: np.ndarray
    spp: int
    evaluations: int
    time_s: float
    sampler: str
    seed: int
    noise: float
    mean_rel_stderr: float

    @classmethod
    def from_sums(cls, sums: Sums, idx, shape, **fields) -> "IBLResult":
        """A result of the points at flat pixel indices *idx* in an image of *shape* ``(H, W)``;
        *fields*: ``spp, evaluations, time_s, sampler, seed``."""
        h, w = shape
        mean, err, gray = sums.mean_and_stderr()
        radiance, stderr, stderr_gray = np.zeros((h * w, 3)), np.zeros((h * w, 3)), np.zeros(h * w)
        radiance[idx], stderr[idx], stderr_gray[idx] = mean, err, gray
        mask = np.zeros(h * w, dtype=bool)
        mask[idx] = True
        noise, rel = noise_levels(mean, err, gray)
        return cls(radiance=radiance.reshape(h, w, 3), stderr=stderr.reshape(h, w, 3),
                   stderr_gray=stderr_gray.reshape(h, w), mask=mask.reshape(h, w), noise=noise,
                   mean_rel_stderr=rel, **fields)

    def summary(self) -> dict:
        """The scalars of this result (JSON-serialisable)."""
        return {"sampler": self.sampler, "spp": self.spp, "evaluations": self.evaluations,
                "seed": self.seed, "time_s": self.time_s, "noise": self.noise,
                "mean_rel_stderr": self.mean_rel_stderr, "pixels": int(self.mask.sum())}
