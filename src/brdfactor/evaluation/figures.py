r"""Figures of the results report (matplotlib, PNG, written atomically).

* :func:`plot_slices` — BRDF slices, exact vs each approximation: luminance
  :math:`Y = 0.2126 R + 0.7152 G + 0.0722 B` of :math:`f(\omega_i, \omega_o)` against
  the signed outgoing angle :math:`\theta_o` in the plane of incidence, one panel per
  incident angle :math:`\theta_i` (default 0°, 30°, 60°, 75°), log *y* axis. With
  :math:`\omega_i = (\sin\theta_i \cos\phi, \sin\theta_i \sin\phi, \cos\theta_i)` and
  :math:`\omega_o = (-\sin\theta_o \cos\phi, -\sin\theta_o \sin\phi, \cos\theta_o)`,
  the mirror direction sits at :math:`\theta_o = +\theta_i`. Isotropic materials get
  the plane :math:`\phi = 0` (x–z); anisotropic ones a second row, :math:`\phi = 90°`
  (y–z, across the tangent).
* :func:`plot_sweeps` — validation relative RMS of the homomorphic fit against λ
  (log *x*) and against the texture resolution.
* :func:`plot_renders` — exact | approximation | ꟻLIP error images, a row per method.

The factor maps themselves are drawn by :func:`brdfactor.plot.factors.plot_factor_maps`
(after the results figure of McCool, Ang & Ahmad 2001).
"""
from __future__ import annotations

import textwrap

import numpy as np

from .._io import atomic_path
from .._optional import require

#: incident angles of the slice panels (degrees)
THETA_I = (0.0, 30.0, 60.0, 75.0)
#: luminance weights (Rec. 709)
LUMA = np.array([0.2126, 0.7152, 0.0722])


def _plt():
    matplotlib = require("matplotlib", "the report's figures")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path, dpi=100):
    plt = _plt()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return path


def slice_directions(theta_i_deg: float, theta_o_deg: np.ndarray, phi_deg: float = 0.0):
    """``(wi, wo)`` of a slice, each ``(N, 3)``: ωi fixed at θi, ωo sweeping the signed
    angle θo in the plane of azimuth φ (θo = +θi is the mirror direction)."""
    ti = np.radians(theta_i_deg)
    to = np.radians(np.asarray(theta_o_deg, dtype=np.float64))
    c, s = np.cos(np.radians(phi_deg)), np.sin(np.radians(phi_deg))
    wi = np.tile([np.sin(ti) * c, np.sin(ti) * s, np.cos(ti)], (to.size, 1))
    wo = np.stack([-np.sin(to) * c, -np.sin(to) * s, np.cos(to)], axis=1)
    return wi, wo


def slice_values(source, theta_i_deg, theta_o_deg, phi_deg=0.0) -> np.ndarray:
    """Luminance of ``source`` along a slice, ``(N,)``; NaN where the source cannot
    give a positive value (measured sources away from their data, below horizon)."""
    wi, wo = slice_directions(theta_i_deg, theta_o_deg, phi_deg)
    try:
        f = np.asarray(source.eval(wi, wo, check=False), dtype=np.float64)
    except Exception:  # noqa: BLE001 - a source that cannot be evaluated there shows no line
        return np.full(wi.shape[0], np.nan)
    y = f @ LUMA
    return np.where(np.isfinite(y) & (y > 0), y, np.nan)


def reference_label(source) -> str:
    """Name of the reference curve or image: "exact", or "measured" for a measured source."""
    return "measured" if getattr(source, "measured", False) else "exact"


def plot_slices(exact, approximations: dict, path=None, *, theta_i=THETA_I, anisotropic=None,
                title: str | None = None, n: int = 181):
    """Slices of the exact BRDF and each approximation (module doc); returns the figure.

    Parameters
    ----------
    exact : BRDFSource
    approximations : dict
        Method name -> BRDFSource (a FactoredBRDF, a SeparableBRDF, ...).
    path : str or Path, optional
        Output PNG.
    theta_i : sequence of float
        Incident angles, degrees.
    anisotropic : bool, optional
        Draw the φ = 90° row as well (default: ``not exact.isotropic``).
    n : int
        Points per slice (θo from −89° to 89°).
    """
    plt = _plt()
    if anisotropic is None:
        anisotropic = not getattr(exact, "isotropic", True)
    phis = (0.0, 90.0) if anisotropic else (0.0,)
    to = np.linspace(-89.0, 89.0, n)
    fig, axes = plt.subplots(len(phis), len(theta_i), figsize=(3.4 * len(theta_i), 3.0 * len(phis)),
                             squeeze=False, sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for r, phi in enumerate(phis):
        for c, ti in enumerate(theta_i):
            ax = axes[r, c]
            y = slice_values(exact, ti, to, phi)
            ax.semilogy(to, y, color="black", lw=2.0, label=reference_label(exact))
            for k, (name, approx) in enumerate(approximations.items()):
                ax.semilogy(to, slice_values(approx, ti, to, phi), color=colors[k % len(colors)],
                            lw=1.2, ls=("-", "--", "-.", ":")[k % 4], label=name)
            ax.axvline(ti, color="0.7", lw=0.6, zorder=0)
            ax.set_title(f"θi = {ti:g}°" + (f", φ = {phi:g}°" if anisotropic else ""), fontsize=9)
            ax.grid(True, which="major", alpha=0.3)
            if r == len(phis) - 1:
                ax.set_xlabel("θo (°, + = mirror side)")
            if c == 0:
                ax.set_ylabel("f luminance (sr⁻¹)")
    axes[0, -1].legend(fontsize=7, loc="best")
    fig.suptitle(title or "slices in the plane of incidence", fontsize=10)
    fig.tight_layout()
    if path is not None:
        _save(fig, path)
    return fig


def plot_sweeps(lam_values, lam_errors, resolutions, res_errors, path=None, *, lam_used=None,
                title: str | None = None):
    """Validation relative RMS against λ (log x) and against texture resolution.

    Parameters
    ----------
    lam_values, lam_errors : sequences of float
        The λ sweep and its errors (NaN for a failed fit).
    resolutions, res_errors : sequences
        Texture sides and their errors.
    lam_used : float, optional
        λ of the other fits, marked by a vertical line.
    """
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9.0, 3.3))
    lam = np.asarray(lam_values, dtype=np.float64)
    pos = lam > 0
    a1.semilogx(lam[pos], np.asarray(lam_errors, dtype=np.float64)[pos], "o-", color="tab:blue")
    if lam_used is not None and lam_used > 0:
        a1.axvline(lam_used, color="0.6", lw=0.8, ls="--", label=f"λ = {lam_used:g} (used)")
        a1.legend(fontsize=8)
    a1.set_xlabel("λ (smoothness)")
    a1.set_ylabel("validation relative RMS")
    a1.set_title("error vs λ", fontsize=9)
    a1.grid(True, which="both", alpha=0.3)
    res = np.asarray(resolutions)
    a2.plot(res, np.asarray(res_errors, dtype=np.float64), "s-", color="tab:orange")
    a2.set_xscale("log", base=2)
    a2.set_xticks(res)
    a2.set_xticklabels([f"{int(r)}²" for r in res])
    a2.set_xlabel("texture resolution")
    a2.set_ylabel("validation relative RMS")
    a2.set_title("error vs resolution", fontsize=9)
    a2.grid(True, which="both", alpha=0.3)
    fig.suptitle(title or "homomorphic fit: error vs λ and resolution", fontsize=10)
    fig.tight_layout()
    if path is not None:
        _save(fig, path)
    return fig


def mask_box(mask, margin: float = 0.04) -> tuple:
    """``(rows, cols)`` slices of the bounding box of the covered pixels of *mask*
    (``(H, W)`` bool), grown by *margin* of the image's larger side; the whole image when
    nothing is covered."""
    m = np.asarray(mask, dtype=bool)
    if not m.any():
        return slice(None), slice(None)
    ys, xs = np.nonzero(m)
    pad = int(round(margin * max(m.shape)))
    return (slice(max(int(ys.min()) - pad, 0), min(int(ys.max()) + pad + 1, m.shape[0])),
            slice(max(int(xs.min()) - pad, 0), min(int(xs.max()) + pad + 1, m.shape[1])))


def plot_renders(exact, rows, path=None, *, title: str | None = None, label: str = "exact", crop=None):
    """A grid of rendered comparisons: a row per method, exact | method | ꟻLIP error.

    Parameters
    ----------
    exact : (H, W, 3) float array in [0, 1]
        The exact BRDF's display image.
    rows : list of (name, image (H, W, 3), error_map (H, W, 3) uint8, metrics dict)
        ``metrics`` may hold ``psnr`` and ``flip`` (shown in the row's title).
    label : str
        Title of the reference column.
    crop : (H, W) bool array, optional
        Coverage mask: every image is cropped to its bounding box (:func:`mask_box`), so
        a slim object such as the Venus fills its panels.

    Panels are sized from the images (about one figure pixel per image pixel, each panel
    2.4 to 6 inches high), keeping their aspect ratio.
    """
    plt = _plt()
    box = mask_box(crop) if crop is not None else (slice(None), slice(None))
    h, w = np.asarray(exact)[box].shape[:2]
    ph = float(np.clip(h / 100.0, 2.4, 6.0))
    pw = ph * w / max(h, 1)
    n = max(len(rows), 1)
    fig, axes = plt.subplots(n, 3, figsize=(3 * pw + 0.9, n * (ph + 0.45) + 0.5), squeeze=False)
    for r, (name, img, err, m) in enumerate(rows):
        for c, (im, heading) in enumerate(((exact, label), (img, name), (err, "ꟻLIP error (0…1)"))):
            ax = axes[r, c]
            im = np.asarray(im)[box]
            ax.imshow(im if im.dtype == np.uint8 else np.clip(im, 0, 1), interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(heading, fontsize=8)
        parts = []
        if m.get("psnr") is not None:
            parts.append(f"PSNR {m['psnr']:.2f} dB")
        if m.get("flip") is not None:
            parts.append(f"ꟻLIP {m['flip']:.4f}")
        axes[r, 0].set_ylabel(name + ("\n" + ", ".join(parts) if parts else ""), fontsize=8)
    wrap = max(int(fig.get_figwidth() * 13), 30)  # characters per title line at 10 pt
    fig.suptitle("\n".join(textwrap.wrap(title or "rendered comparison", wrap)), fontsize=10)
    fig.tight_layout()
    if path is not None:
        _save(fig, path)
    return fig
