r"""Image error metrics: PSNR, ꟻLIP, relative error maps.

PSNR
----
.. math:: \mathrm{PSNR} = 10 \log_{10} \frac{\text{peak}^2}{\mathrm{MSE}}, \qquad
          \mathrm{MSE} = \frac{1}{3|M|} \sum_{x \in M} \sum_c (a_c(x) - b_c(x))^2

over the pixels :math:`M` of an optional mask and all three channels; identical
images give :math:`+\infty`. On display images (sRGB-encoded, in [0, 1]) the peak is 1
(:func:`psnr`). On linear HDR radiance there is no natural peak: :func:`psnr_hdr` uses
the maximum of the *reference* over the mask, so the figure is invariant to a common
scale of both images (document it as "HDR PSNR, peak = max of the reference").

ꟻLIP
----
NVIDIA's perceptual difference evaluator (Andersson et al., "FLIP: A Difference
Evaluator for Alternating Images", HPG 2020), LDR mode, through the ``flip-evaluator``
package (``render`` extra), at its default 67 pixels per degree. 0 means identical;
the mean over the image is reported. When a mask is given, the mean is taken over
the masked pixels of the per-pixel error map.
"""
from __future__ import annotations

import numpy as np

from .._optional import require
from ..errors import InputError


def _pair(a, b):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise InputError(f"images differ in shape: {a.shape} vs {b.shape}")
    return a, b


def mse(a, b, mask=None) -> float:
    """Mean squared difference over the (masked) pixels and all channels."""
    a, b = _pair(a, b)
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        a, b = a[mask], b[mask]
    if a.size == 0:
        raise InputError("no pixels to compare (empty mask)")
    return float(np.mean((a - b) ** 2))


def psnr(a, b, mask=None, peak: float = 1.0) -> float:
    """PSNR in dB of two display images in [0, 1] (``inf`` when identical).

    Parameters
    ----------
    a, b : (H, W, 3) arrays
        Reference and test, same shape (uint8 images are scaled by 1/255).
    mask : (H, W) bool, optional
        Compare only these pixels.
    peak : float
        The signal peak (1 for [0, 1] images).
    """
    a = np.asarray(a)
    b = np.asarray(b)
    if a.dtype == np.uint8:
        a = a / 255.0
    if b.dtype == np.uint8:
        b = b / 255.0
    m = mse(a, b, mask)
    return float("inf") if m == 0 else float(10.0 * np.log10(peak * peak / m))


def psnr_hdr(reference, test, mask=None) -> float:
    """PSNR of linear HDR images with peak = max of the reference over the mask."""
    ref = np.asarray(reference, dtype=np.float64)
    sel = ref if mask is None else ref[np.asarray(mask, dtype=bool)]
    peak = float(sel.max()) if sel.size else 0.0
    if not peak > 0:
        raise InputError("HDR PSNR needs a reference with a positive maximum")
    return psnr(ref, test, mask, peak=peak)


def relative_error_map(reference, test, eps: float = 1e-3) -> np.ndarray:
    r"""Per-pixel relative error :math:`\frac{|t - r|}{\max(|r|, \epsilon)}`, mean over
    channels, ``(H, W)`` float64 (``eps`` keeps dark pixels from dominating)."""
    r, t = _pair(reference, test)
    return np.mean(np.abs(t - r) / np.maximum(np.abs(r), eps), axis=-1)


def abs_error_map(reference, test) -> np.ndarray:
    """Per-pixel absolute error, mean over channels, ``(H, W)``."""
    r, t = _pair(reference, test)
    return np.mean(np.abs(t - r), axis=-1)


def flip(reference, test, mask=None, *, ppd: float = 67.0):
    """Mean LDR ꟻLIP error and its per-pixel map.

    Parameters
    ----------
    reference, test : (H, W, 3) arrays
        Display (sRGB-encoded) images in [0, 1] (uint8 images are scaled by 1/255).
    mask : (H, W) bool, optional
        Average only over these pixels.
    ppd : float
        Pixels per degree of visual angle (FLIP's default 67).

    Returns
    -------
    mean : float
    error_map : (H, W) float32 in [0, 1]

    Raises
    ------
    MissingDependencyError
        ``flip-evaluator`` is not installed.
    """

    fl = require("flip_evaluator", "the FLIP image metric")
    ims = []
    for im in (reference, test):
        im = np.asarray(im)
        im = im / 255.0 if im.dtype == np.uint8 else im
        ims.append(np.ascontiguousarray(np.clip(im, 0.0, 1.0), dtype=np.float32))
    if ims[0].shape != ims[1].shape or ims[0].ndim != 3 or ims[0].shape[2] != 3:
        raise InputError(f"FLIP needs two (H, W, 3) images of one shape, got {ims[0].shape}, {ims[1].shape}")
    err, mean, _ = fl.evaluate(ims[0], ims[1], "LDR", inputsRGB=True, applyMagma=False,
                               computeMeanError=True, parameters={"ppd": float(ppd)})
    err = np.asarray(err, dtype=np.float32)
    if err.ndim == 3:
        err = err[..., 0]
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        mean = float(err[m].mean()) if m.any() else 0.0
    return float(mean), err


def compare(reference_srgb, test_srgb, reference_hdr=None, test_hdr=None, mask=None) -> dict:
    """All metrics of a test image against a reference, as a JSON-ready dict:
    ``psnr`` (display, dB), ``psnr_hdr`` (if HDR given), ``flip`` (mean LDR ꟻLIP),
    ``rel_error_mean`` / ``rel_error_p99`` (HDR relative error over the mask), and the
    same over the mask (``*_masked``) when a mask is given."""
    out = {"psnr": psnr(reference_srgb, test_srgb), "flip": flip(reference_srgb, test_srgb)[0]}
    if mask is not None and np.asarray(mask).any():
        out["psnr_masked"] = psnr(reference_srgb, test_srgb, mask)
        out["flip_masked"] = flip(reference_srgb, test_srgb, mask)[0]
    if reference_hdr is not None and test_hdr is not None:
        try:
            out["psnr_hdr"] = psnr_hdr(reference_hdr, test_hdr, mask)
        except InputError:
            out["psnr_hdr"] = None
        rel = relative_error_map(reference_hdr, test_hdr)
        sel = rel[np.asarray(mask, dtype=bool)] if mask is not None else rel.ravel()
        if sel.size:
            out["rel_error_mean"] = float(sel.mean())
            out["rel_error_p99"] = float(np.percentile(sel, 99))
    return out
