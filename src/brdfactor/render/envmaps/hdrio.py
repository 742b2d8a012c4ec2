"""Linear HDR images: read and write Radiance ``.hdr``, OpenEXR ``.exr`` and ``.pfm``.

Every reader returns ``float32 (H, W, 3)`` linear values, rows top to bottom, and
validates the *whole* file before anything uses it: a damaged, truncated or foreign
file is a :class:`~brdfactor.errors.FileFormatError` naming the file and the problem.
Every writer writes atomically (:func:`brdfactor._io.atomic_path`).

Which code reads what, and why
------------------------------
* **OpenEXR** (``.exr``): the ``OpenEXR`` Python bindings (``pip install openexr``, the
  Academy Software Foundation's reference implementation, wheels for Linux, macOS and
  Windows, about 5 MB, reads straight into numpy; in the ``render`` extra, loaded
  lazily through :func:`brdfactor._optional.require`). Every compression, half and
  float channels, ``RGB``/``RGBA`` or luminance ``Y``; the first part of a multi-part
  file. Written as float32 RGB, ZIP compression.
* **Radiance RGBE** (``.hdr``): a reader of our own (new-style run-length scanlines,
  flat scanlines, old-style runs; any of the eight resolution-line orientations;
  ``EXPOSURE=`` divided out as the format specifies; value = mantissa · 2^(E−136),
  zero for E = 0, as Greg Ward's ``rgbe.c``). No maintained wheel reads both formats:
  ``opencv-python-headless`` 5.x reads ``.hdr`` but its wheels are built without
  OpenEXR (and it is a 170 MB dependency that reports a bad file as ``None`` plus a
  line on stderr); ``imageio`` needs a plugin for either (FreeImage's binary is a
  separate download). The format is small and documented, and our reader checks
  every scanline. Written flat (uncompressed RGBE; valid for every reader),
  mantissas truncated as ``rgbe.c`` does: each channel is within 2⁻⁷ of the pixel's
  largest channel (:data:`RGBE_PRECISION`).
* **PFM** (``.pfm``, Portable Float Map): trivial, ours; float32, bit-exact round trip
  (``PF`` colour or ``Pf`` grey, either byte order; written little-endian).
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from ..._io import atomic_path, require_regular_file
from ..._optional import require
from ...errors import FileFormatError, InputError

#: largest side accepted from a file header (before anything is allocated)
MAX_SIDE = 32768
#: largest pixel count accepted (a 16k x 8k map: 128 M pixels, 1.5 GB as float32 RGB)
MAX_PIXELS = 16384 * 8192
#: relative precision of an RGBE round trip: |decoded - x| <= this x max(r, g, b) per pixel
RGBE_PRECISION = 2.0 ** -7
#: the suffixes :func:`read_linear_image` and :func:`write_linear_image` know
SUFFIXES = (".hdr", ".exr", ".pfm")

_EXR_MAGIC = b"\x76\x2f\x31\x01"


# -- reading ---------------------------------------------------------------------------
def read_linear_image(path: str | os.PathLike) -> np.ndarray:
    """A linear HDR image ``float32 (H, W, 3)`` (rows top to bottom) from *path*.

    The format is told by the file's first bytes (``#?`` Radiance, ``PF``/``Pf`` PFM,
    the OpenEXR magic number), not its name. Non-finite or negative values are refused.

    Raises
    ------
    FileFormatError
        A missing, unreadable, damaged or truncated file, or one of another format.
    """
    path = Path(path)
    head = _head(path)
    if head.startswith(b"#?"):
        image = _read_rgbe(path)
    elif head[:2] in (b"PF", b"Pf"):
        image = _read_pfm(path)
    elif head.startswith(_EXR_MAGIC):
        image = _read_exr(path)
    else:
        raise FileFormatError(path, "not a Radiance .hdr, OpenEXR .exr or .pfm image "
                                    f"(first bytes {head[:8]!r})")
    _check_values(path, image)
    return image


def _head(path: Path) -> bytes:
    require_regular_file(path, "an image")
    try:
        with open(path, "rb") as fh:
            return fh.read(16)
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror or exc})") from None


def _read_bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror or exc})") from None


def _check_size(path: Path, height: int, width: int) -> None:
    if not (1 <= height <= MAX_SIDE and 1 <= width <= MAX_SIDE) or height * width > MAX_PIXELS:
        raise FileFormatError(path, f"image size {width}x{height} is out of range (sides 1..{MAX_SIDE}, "
                                    f"at most {MAX_PIXELS:,} pixels)")


def _check_values(path: Path, image: np.ndarray) -> None:
    bad = ~np.isfinite(image)
    if bad.any():
        raise FileFormatError(path, f"{int(bad.any(axis=-1).sum())} pixels are NaN or infinite")
    if (image < 0).any():
        raise FileFormatError(path, f"{int((image < 0).any(axis=-1).sum())} pixels are negative "
                                    f"(minimum {float(image.min()):.4g}); radiance must be >= 0")


# -- Radiance RGBE ---------------------------------------------------------------------
_RES = re.compile(rb"([-+])([XY]) +(\d+) +([-+])([XY]) +(\d+)")


def _rgbe_header(path: Path, data: bytes):
    """``(header lines, resolution match, offset of the pixels)``."""
    end = data.find(b"\n\n")
    if end < 0:
        raise FileFormatError(path, "truncated Radiance header (no blank line before the resolution line)")
    lines = data[:end].split(b"\n")
    if not (lines[0].startswith(b"#?RADIANCE") or lines[0].startswith(b"#?RGBE")):
        raise FileFormatError(path, f"not a Radiance file (first line {lines[0][:40]!r})")
    nl = data.find(b"\n", end + 2)
    if nl < 0:
        raise FileFormatError(path, "truncated: no resolution line after the header")
    m = _RES.fullmatch(data[end + 2:nl].strip())
    if m is None or m.group(2) == m.group(5):
        raise FileFormatError(path, f"bad resolution line {data[end + 2:nl][:40]!r} (expected e.g. '-Y 512 +X 1024')")
    return lines[1:], m, nl + 1


def _rgbe_exposure(path: Path, lines) -> float:
    exposure = 1.0
    for line in lines:
        key, _, value = line.partition(b"=")
        key = key.strip()
        if key == b"FORMAT" and value.strip() != b"32-bit_rle_rgbe":
            raise FileFormatError(path, f"Radiance FORMAT {value.strip().decode('latin-1')!r} is not "
                                        "supported (only 32-bit_rle_rgbe, RGB primaries)")
        if key == b"EXPOSURE":
            try:
                e = float(value)
            except ValueError:
                raise FileFormatError(path, f"bad EXPOSURE line {line[:40]!r}") from None
            if not (np.isfinite(e) and e > 0):
                raise FileFormatError(path, f"EXPOSURE must be a positive number, got {e}")
            exposure *= e
    return exposure


def _read_rgbe(path: Path) -> np.ndarray:
    data = _read_bytes(path)
    lines, m, offset = _rgbe_header(path, data)
    exposure = _rgbe_exposure(path, lines)
    n_lines, n_pixels = int(m.group(3)), int(m.group(6))
    slow_y = m.group(2) == b"Y"
    _check_size(path, n_lines if slow_y else n_pixels, n_pixels if slow_y else n_lines)
    raw = np.empty((n_lines, n_pixels, 4), dtype=np.uint8)
    pos = offset
    for i in range(n_lines):
        pos = _rgbe_scanline(path, data, pos, raw[i], i, n_lines)
    if pos != len(data):
        raise FileFormatError(path, f"{len(data) - pos} unexpected bytes after the last scanline")
    image = _rgbe_decode(raw)
    if exposure != 1.0:
        image /= np.float32(exposure)
    # orient: rows top to bottom (-Y), columns left to right (+X); natural order is -Y, +X
    natural = {b"Y": b"-", b"X": b"+"}
    if m.group(1) != natural[m.group(2)]:
        image = image[::-1]
    if m.group(4) != natural[m.group(5)]:
        image = image[:, ::-1]
    if not slow_y:
        image = image.transpose(1, 0, 2)
    return np.ascontiguousarray(image)


def _rgbe_decode(raw: np.ndarray) -> np.ndarray:
    e = raw[..., 3].astype(np.int32)
    scale = np.where(e > 0, np.ldexp(np.float32(1.0), e - 136), np.float32(0.0)).astype(np.float32)
    return raw[..., :3].astype(np.float32) * scale[..., None]


def _rgbe_scanline(path: Path, data: bytes, pos: int, out: np.ndarray, i: int, n: int) -> int:
    """Decode scanline *i* at *pos* into ``out`` ``(W, 4)``; returns the next position."""
    width = out.shape[0]
    where = f"scanline {i + 1} of {n}"
    head = data[pos:pos + 4]
    if len(head) < 4:
        raise FileFormatError(path, f"truncated: the data end at {where}")
    if 8 <= width < 32768 and head[0] == 2 and head[1] == 2 and head[2] < 128:
        if (head[2] << 8 | head[3]) != width:
            raise FileFormatError(path, f"corrupt run-length data at {where} (its length "
                                        f"{head[2] << 8 | head[3]} is not the width {width})")
        return _rgbe_rle(path, data, pos + 4, out, where)
    return _rgbe_flat(path, data, pos, out, where)


def _rgbe_rle(path: Path, data: bytes, pos: int, out: np.ndarray, where: str) -> int:
    """New-style run-length scanline: four channels one after the other."""
    width, size = out.shape[0], len(data)
    for c in range(4):
        j = 0
        while j < width:
            if pos >= size:
                raise FileFormatError(path, f"truncated: the data end at {where}")
            count = data[pos]
            if count > 128:
                count -= 128
                if j + count > width or pos + 1 >= size:
                    raise FileFormatError(path, f"corrupt run-length data at {where} "
                                          "(a run overruns the scanline)" if j + count > width
                                          else f"truncated: the data end at {where}")
                out[j:j + count, c] = data[pos + 1]
                pos += 2
            else:
                if count == 0 or j + count > width:
                    raise FileFormatError(path, f"corrupt run-length data at {where} "
                                                f"({'a zero-length run' if count == 0 else 'a run overruns the scanline'})")
                chunk = data[pos + 1:pos + 1 + count]
                if len(chunk) < count:
                    raise FileFormatError(path, f"truncated: the data end at {where}")
                out[j:j + count, c] = np.frombuffer(chunk, dtype=np.uint8)
                pos += 1 + count
            j += count
    return pos


def _rgbe_flat(path: Path, data: bytes, pos: int, out: np.ndarray, where: str) -> int:
    """Flat RGBE pixels, with old-style runs (``1 1 1 n``: repeat the previous pixel)."""
    width = out.shape[0]
    j, shift = 0, 0
    while j < width:
        px = data[pos:pos + 4]
        if len(px) < 4:
            raise FileFormatError(path, f"truncated: the data end at {where}")
        if px[0] == 1 and px[1] == 1 and px[2] == 1:
            if j == 0:
                raise FileFormatError(path, f"corrupt old-style run at the start of {where}")
            count = px[3] << shift
            if j + count > width:
                raise FileFormatError(path, f"corrupt old-style run at {where} (it overruns the scanline)")
            out[j:j + count] = out[j - 1]
            j += count
            shift += 8
            pos += 4
            continue
        shift = 0
        # a run of plain pixels up to the next possible old-style marker: vectorised
        stop = min(width - j, (len(data) - pos) // 4)
        block = np.frombuffer(data, dtype=np.uint8, count=4 * stop, offset=pos).reshape(stop, 4)
        marks = np.flatnonzero((block[:, 0] == 1) & (block[:, 1] == 1) & (block[:, 2] == 1))
        take = int(marks[0]) if marks.size else stop
        out[j:j + take] = block[:take]
        j += take
        pos += 4 * take
    return pos


# -- PFM -------------------------------------------------------------------------------
_PFM = re.compile(rb"(P[Ff])\s+(\d+)\s+(\d+)\s+(\S+)\s")


def _read_pfm(path: Path) -> np.ndarray:
    data = _read_bytes(path)
    m = _PFM.match(data[:256])
    if m is None:
        raise FileFormatError(path, "bad PFM header (expected 'PF' or 'Pf', 'WIDTH HEIGHT', 'SCALE')")
    kind, width, height, pos = m.group(1), int(m.group(2)), int(m.group(3)), m.end()
    try:
        scale = float(m.group(4))
    except ValueError:
        raise FileFormatError(path, f"bad PFM scale {m.group(4)[:20]!r}") from None
    if scale == 0 or not np.isfinite(scale):
        raise FileFormatError(path, f"bad PFM scale {scale} (its sign is the byte order: not 0)")
    _check_size(path, height, width)
    channels = 3 if kind == b"PF" else 1
    need = width * height * channels * 4
    if len(data) - pos < need:
        raise FileFormatError(path, f"truncated: {len(data) - pos} bytes of pixels, {need} needed for "
                                    f"{width}x{height}x{channels} floats")
    if len(data) - pos > need:
        raise FileFormatError(path, f"{len(data) - pos - need} unexpected bytes after the pixels")
    dtype = np.dtype("<f4" if scale < 0 else ">f4")
    image = np.frombuffer(data, dtype=dtype, count=need // 4, offset=pos).reshape(height, width, channels)
    image = image[::-1].astype(np.float32)  # PFM rows run bottom to top
    return np.ascontiguousarray(np.repeat(image, 3, axis=2) if channels == 1 else image)


# -- OpenEXR ---------------------------------------------------------------------------
def _openexr():
    return require("OpenEXR", "reading and writing OpenEXR .exr images")


def _read_exr(path: Path) -> np.ndarray:
    exr = _openexr()
    try:
        with exr.File(str(path)) as f:
            if not f.parts:
                raise FileFormatError(path, "damaged or truncated OpenEXR file (no readable part)")
            channels = {name: np.asarray(ch.pixels) for name, ch in f.parts[0].channels.items()}
    except FileFormatError:
        raise
    except Exception as exc:  # noqa: BLE001 - the bindings raise RuntimeError, ValueError, ...
        raise FileFormatError(path, f"damaged or truncated OpenEXR file ({exc})") from None
    if "RGB" in channels or "RGBA" in channels:
        image = channels.get("RGB", channels.get("RGBA"))[..., :3]
    elif "Y" in channels:
        image = np.repeat(np.asarray(channels["Y"])[..., None], 3, axis=2)
    else:
        raise FileFormatError(path, f"no RGB or Y channels (it has {', '.join(sorted(channels)) or 'none'})")
    if image.ndim != 3 or image.dtype.kind != "f":
        raise FileFormatError(path, f"unsupported channel data ({image.dtype}, shape {image.shape}); "
                                    "expected half or float RGB")
    _check_size(path, image.shape[0], image.shape[1])
    return np.ascontiguousarray(image, dtype=np.float32)


# -- writing ---------------------------------------------------------------------------
def _as_image(image) -> np.ndarray:
    a = np.asarray(image, dtype=np.float32)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    if a.ndim != 3 or a.shape[2] != 3 or a.shape[0] < 1 or a.shape[1] < 1:
        raise InputError(f"a linear image must be (H, W, 3) or (H, W), got shape {np.shape(image)}")
    if not np.isfinite(a).all():
        raise InputError("a linear image must be finite (NaN or infinite values found)")
    if (a < 0).any():
        raise InputError(f"a linear image must be >= 0 (minimum {float(a.min()):.4g})")
    return np.ascontiguousarray(a)


def write_linear_image(path: str | os.PathLike, image) -> None:
    """Write the linear image *image* ``(H, W, 3)`` (or ``(H, W)``), rows top to bottom,
    to *path*, atomically; the format is the suffix: ``.hdr``, ``.exr`` or ``.pfm``.

    Values must be finite and >= 0 (what the readers accept). ``.pfm`` and ``.exr``
    keep float32 exactly; ``.hdr`` stores RGBE (precision :data:`RGBE_PRECISION`).
    """
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise InputError(f"{os.fspath(path)}: cannot tell the HDR format from the suffix {suffix!r}; "
                         f"use one of {', '.join(SUFFIXES)}")
    a = _as_image(image)
    with atomic_path(path) as tmp:
        if suffix == ".pfm":
            header = f"PF\n{a.shape[1]} {a.shape[0]}\n-1.0\n".encode("ascii")
            tmp.write_bytes(header + a[::-1].astype("<f4").tobytes())
        elif suffix == ".hdr":
            header = (b"#?RADIANCE\n# written by brdfactor\nFORMAT=32-bit_rle_rgbe\n\n"
                      + f"-Y {a.shape[0]} +X {a.shape[1]}\n".encode("ascii"))
            tmp.write_bytes(header + rgbe_encode(a).tobytes())
        else:
            exr = _openexr()
            header = {"compression": exr.ZIP_COMPRESSION, "type": exr.scanlineimage}
            with exr.File(header, {"RGB": a}) as f:
                f.write(str(tmp))


def rgbe_encode(image) -> np.ndarray:
    """``uint8 (H, W, 4)`` RGBE of *image* ``(H, W, 3)``, as Greg Ward's ``rgbe.c``
    (mantissas truncated; values below 1e-32 and negative values become 0)."""
    a = np.maximum(np.asarray(image, dtype=np.float64), 0.0)
    v = a.max(axis=-1)
    mant, exp = np.frexp(v)
    ok = v >= 1e-32
    factor = np.where(ok, mant * 256.0 / np.where(ok, v, 1.0), 0.0)
    out = np.zeros(a.shape[:-1] + (4,), dtype=np.uint8)
    out[..., :3] = np.clip(a * factor[..., None], 0, 255).astype(np.uint8)
    out[..., 3] = np.where(ok, exp + 128, 0).clip(0, 255).astype(np.uint8)
    return out
