"""Writing images, atomically: display PNGs, HDR radiance, error heat maps.

* :func:`write_png` — (H, W, 3) display image (float in [0, 1], or uint8), 8-bit sRGB PNG.
* :func:`write_hdr` — linear radiance as ``.pfm`` (Portable Float Map, 32-bit float RGB,
  little-endian, rows bottom-to-top as the format requires; read by most HDR
  viewers and by :func:`read_pfm`) or ``.npy``. OpenEXR is not written: it would need
  the ``openexr`` package, which brdfactor does not depend on.
* :func:`heatmap` / :func:`write_heatmap` — a scalar error map through a perceptual
  colour map: matplotlib's ``magma`` when matplotlib (the ``plot`` extra) is
  installed, else a built-in black–red–yellow–white ramp.

Every writer goes through :func:`brdfactor._io.atomic_path`: a failed write leaves
no partial file.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._io import atomic_path
from ..errors import FileFormatError, InputError
from .metrics import abs_error_map

#: the built-in ramp: (position, RGB) stops, black -> red -> yellow -> white
_RAMP = np.array([[0.0, 0.0, 0.0, 0.0], [0.35, 0.75, 0.05, 0.1], [0.7, 1.0, 0.8, 0.1],
                  [1.0, 1.0, 1.0, 1.0]])


def to_uint8(image) -> np.ndarray:
    """(H, W, 3) float display image in [0, 1] (clipped) or uint8 -> uint8."""
    im = np.asarray(image)
    if im.ndim != 3 or im.shape[2] not in (3, 4):
        raise InputError(f"an image must have shape (H, W, 3), got {im.shape}")
    if im.dtype == np.uint8:
        return np.ascontiguousarray(im[..., :3])
    im = np.nan_to_num(np.asarray(im[..., :3], dtype=np.float64), nan=0.0)
    return np.round(np.clip(im, 0.0, 1.0) * 255.0).astype(np.uint8)


def write_png(path: str | os.PathLike, image) -> Path:
    """Write a display image as an 8-bit RGB PNG, atomically."""
    from PIL import Image

    path = Path(path)
    arr = to_uint8(image)
    with atomic_path(path, suffix=".png") as tmp:
        Image.fromarray(arr, "RGB").save(tmp, format="PNG")
    return path


def write_hdr(path: str | os.PathLike, radiance) -> Path:
    """Write linear radiance (H, W, 3) as ``.pfm`` or ``.npy`` (by the suffix), atomically."""
    path = Path(path)
    a = np.asarray(radiance, dtype=np.float32)
    if a.ndim != 3 or a.shape[2] != 3:
        raise InputError(f"HDR image must have shape (H, W, 3), got {a.shape}")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        with atomic_path(path, suffix=".npy") as tmp:
            with open(tmp, "wb") as fh:
                np.save(fh, a, allow_pickle=False)
    elif suffix == ".pfm":
        h, w, _ = a.shape
        data = np.ascontiguousarray(a[::-1]).astype("<f4").tobytes()
        with atomic_path(path, suffix=".pfm") as tmp:
            tmp.write_bytes(f"PF\n{w} {h}\n-1.0\n".encode("ascii") + data)
    else:
        raise InputError(f"{path}: HDR output must be .pfm or .npy (OpenEXR is not supported)")
    return path


def read_pfm(path: str | os.PathLike) -> np.ndarray:
    """Read an RGB ``.pfm`` file into an (H, W, 3) float32 array (top row first)."""
    path = Path(path)
    raw = path.read_bytes()
    parts = raw.split(b"\n", 3)
    if len(parts) < 4 or parts[0].strip() != b"PF":
        raise FileFormatError(path, "not an RGB PFM file (no 'PF' header)")
    try:
        w, h = (int(x) for x in parts[1].split())
        scale = float(parts[2])
    except ValueError:
        raise FileFormatError(path, "bad PFM header") from None
    dtype = "<f4" if scale < 0 else ">f4"
    if len(parts[3]) != w * h * 12:
        raise FileFormatError(path, f"PFM data has {len(parts[3])} bytes, expected {w * h * 12}")
    a = np.frombuffer(parts[3], dtype=dtype).reshape(h, w, 3)
    return a[::-1].astype(np.float32)


def _ramp(x: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(x, _RAMP[:, 0], _RAMP[:, c]) for c in (1, 2, 3)], axis=-1)


def heatmap(values, vmax: float | None = None, cmap: str = "magma") -> np.ndarray:
    """Colour a scalar map (H, W) in [0, vmax] -> (H, W, 3) uint8.

    ``vmax`` defaults to the 99th percentile of the finite values (so a few outliers
    do not wash the map out); values are clipped to [0, vmax].
    """
    v = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=0.0, posinf=0.0)
    if v.ndim != 2:
        raise InputError(f"a heat map needs an (H, W) array, got {v.shape}")
    if vmax is None:
        vmax = float(np.percentile(v, 99)) if v.size else 1.0
    vmax = vmax if vmax > 0 else 1.0
    x = np.clip(v / vmax, 0.0, 1.0)
    try:
        from matplotlib import colormaps

        rgb = colormaps[cmap](x)[..., :3]
    except ImportError:
        rgb = _ramp(x)
    return to_uint8(rgb)


def write_heatmap(path: str | os.PathLike, values, vmax: float | None = None) -> Path:
    """Write :func:`heatmap` of *values* as a PNG, atomically."""
    return write_png(path, heatmap(values, vmax))


def difference_image(reference, test, *, scale: float | None = None) -> np.ndarray:
    """Heat map of the mean absolute per-pixel difference of two display images,
    ``(H, W, 3)`` uint8 (``scale`` = the difference shown as white; default: 99th
    percentile)."""

    r = np.asarray(reference)
    t = np.asarray(test)
    r = r / 255.0 if r.dtype == np.uint8 else r
    t = t / 255.0 if t.dtype == np.uint8 else t
    return heatmap(abs_error_map(r, t), scale)
