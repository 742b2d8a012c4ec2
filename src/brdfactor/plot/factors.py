r"""The factor-maps figure, after the 2001 paper's results figure.

For each texture of a :class:`~brdfactor.factor.FactoredBRDF` the map is shown
enlarged (nearest-neighbour, as texels), normalised so its maximum over the hemisphere
(the texels inside the outline, :func:`hemisphere_texels`) is white (p′, q′ in the
paper's notation: the textures divided by their maxima), with the
hemisphere's outline drawn on it; beside them a swatch of the colour α and its
values. Texels outside the outline are never looked up by directions above the
horizon (they are only seen through bilinear filtering at the edge).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .._io import atomic_path
from .._optional import require


def hemisphere_texels(hmap, shape) -> np.ndarray:
    """``(H, W)`` bool: the texels of an ``H×W`` texture of map *hmap* whose centres lie
    inside the hemisphere's outline (the disc of radius ``shrink/2`` of the parabolic and
    orthographic maps, the square of side ``shrink`` of the others): the texels that
    directions above the horizon look up."""
    h, w = int(shape[0]), int(shape[1])
    t, s = np.meshgrid((np.arange(h) + 0.5) / h, (np.arange(w) + 0.5) / w, indexing="ij")
    shrink = float(getattr(hmap, "shrink", 1.0))
    if getattr(hmap, "map_name", "") in ("parabolic", "orthographic"):
        return (s - 0.5) ** 2 + (t - 0.5) ** 2 <= (0.5 * shrink) ** 2
    return (np.abs(s - 0.5) <= 0.5 * shrink) & (np.abs(t - 0.5) <= 0.5 * shrink)


def texture_image(tex: np.ndarray, scale: int = 8, log: bool = False, mask=None) -> np.ndarray:
    """An ``(H·scale, W·scale, 3)`` float image of a texture in [0, 1], row 0 at the top.

    The texture is divided by its maximum over *mask* (``(H, W)`` bool, e.g.
    :func:`hemisphere_texels`; default every texel), so texels that are never looked up
    cannot darken the valid region; values above that maximum are clipped to 1 (white).
    ``log=True`` shows log values (1/256 .. 1 mapped to 0 .. 1), which reveals the
    dynamic range of specular factors.
    """
    t = np.asarray(tex, dtype=np.float64)
    region = t if mask is None or not np.any(mask) else t[np.asarray(mask, dtype=bool)]
    t = np.clip(t / max(float(region.max()), 1e-300), 0.0, 1.0)
    if log:
        t = np.clip(1.0 + np.log2(np.maximum(t, 2.0 ** -8)) / 8.0, 0.0, 1.0)
    return np.repeat(np.repeat(t, scale, axis=0), scale, axis=1)


def alpha_swatch(alpha) -> np.ndarray:
    """The colour of α as a display RGB triple in [0, 1]: α divided by its largest channel,
    sRGB-encoded (so the swatch shows the hue and saturation of the scale)."""
    a = np.maximum(np.asarray(alpha, dtype=np.float64).reshape(-1)[:3], 0.0)
    a = a / max(float(a.max()), 1e-300)
    return np.where(a <= 0.0031308, 12.92 * a, 1.055 * np.power(a, 1 / 2.4) - 0.055)


def save_texture_pngs(fac, directory, scale: int = 8) -> list:
    """Write each texture as an enlarged 8-bit PNG ``<name>.png``; returns the paths."""

    from PIL import Image

    paths = []
    for name, tex, m in zip(fac.layout.texture_names, fac.textures, fac.maps):
        img = (np.clip(texture_image(tex, scale, mask=hemisphere_texels(m, tex.shape)), 0, 1) * 255
               + 0.5).astype(np.uint8)
        p = Path(directory) / f"{name}.png"
        with atomic_path(p) as tmp:
            Image.fromarray(img).save(tmp, format="PNG")
        paths.append(p)
    return paths


def plot_factor_maps(fac, path=None, *, title: str | None = None, log: bool = False):
    """Draw the factor maps and α; save to *path* (PNG) if given; return the figure.

    Parameters
    ----------
    fac : FactoredBRDF
    path : str or Path, optional
        Output PNG, written atomically.
    log : bool
        Show log-scaled maps (see :func:`texture_image`).
    """
    matplotlib = require("matplotlib", "plotting factor maps")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    n = fac.layout.n_textures
    fig, axes = plt.subplots(1, n + 1, figsize=(3.2 * (n + 1), 3.6),
                             gridspec_kw={"width_ratios": [1] * n + [0.6]})
    for k, (name, tex, m) in enumerate(zip(fac.layout.texture_names, fac.textures, fac.maps)):
        ax = axes[k]
        h, w = tex.shape[:2]
        ax.imshow(texture_image(tex, 1, log, mask=hemisphere_texels(m, tex.shape)), interpolation="nearest",
                  extent=(0, 1, 1, 0))
        # outline of the upper hemisphere in (s, t)
        if m.map_name in ("parabolic", "orthographic"):
            ax.add_patch(Circle((0.5, 0.5), 0.5 * m.shrink, fill=False, color="tab:red", lw=0.8))
        else:
            e = 0.5 * (1 - m.shrink)
            ax.add_patch(Rectangle((e, e), m.shrink, m.shrink, fill=False, color="tab:red", lw=0.8))
        uses = [p for p, t in fac.layout.factors if t == k]
        ax.set_title(f"{name}′({', '.join(uses)})  {w}×{h} {m.map_name}", fontsize=9)
        ax.set_xlabel("s")
        ax.set_ylabel("t")
        ax.set_xticks([0, 0.5, 1])
        ax.set_yticks([0, 0.5, 1])
    ax = axes[-1]
    a = np.asarray(fac.alphas[0])  # the first term's α (a sum's others are in the title)
    ax.imshow(alpha_swatch(a)[None, None, :], extent=(0, 1, 0, 1))
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title("α (R, G, B)", fontsize=9)
    ax.set_xlabel("\n".join(f"{c} {v:.4g}" for c, v in zip("RGB", a)), fontsize=9)
    fig.suptitle(title or f"{fac.name}: f ≈ " + fac.formula(), fontsize=10)
    fig.tight_layout()
    if path is not None:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, format="png")
    return fig
