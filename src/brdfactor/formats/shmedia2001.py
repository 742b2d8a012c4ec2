r"""The 2001 database of homomorphic factorizations (Sh media layout).

M. McCool, J. Ang, A. Ahmad, "Homomorphic Factorization of BRDFs for
High-Performance Rendering", SIGGRAPH 2001. The University of Waterloo CGL published
its factorizations as 8-bit parabolic maps; the Sh shading language's media
(``libsh-archive/shmedia``, ``brdfs/``) ship them in two layouts:

**Database layout** — a material is ``NAME.txt`` plus PNGs beside it::

    line 1  name                       e.g. "Leather"
    line 2  type flag                  0 plain p·q·p, 1 plus a specular h-map, 2 specular only
    line 3  alpha R G B                e.g. "0.38579 0.31071 0.16396"
    line 4  a number (meaning unknown; 2.74 for leather, 26.05 for garnet red) -> meta
    NAME_0.png  p   (flag 0, 1)   |  flag 2: the specular h-map (NAME_0.png, as in
    NAME_1.png  q   (flag 0, 1)   |  garnetred64_spec; NAME_2.png is accepted too)
    NAME_2.png  extra specular h-map (flag 1)

(``NAME_k_m.png`` files beside them are smaller mipmap levels; ignored.)

**Older layout** (the satin) — a folder with ``NAMEp.png``, ``NAMEq.png`` and a file
``alpha`` holding α for R, G, B one a line.

Reconstruction, as the Sh demo shaders do it (``HomomorphicShader``, ``SatinShader``
in libsh-archive/shrike):

.. math:: f(\omega_i, \omega_o) = \alpha \cdot p(\omega_i)\, q(h)\, p(\omega_o),
          \qquad s = \tfrac12 + \tfrac{7}{16}\frac{x}{1+z},\quad
          t = \tfrac12 + \tfrac{7}{16}\frac{y}{1+z}

(Sh's ``parabolic_norm``), texel value = byte/255, bilinear lookups. That is
:class:`~brdfactor.factor.maps.ParabolicMap` with its default shrink 7/8 and layout
``pqp``. Row order: Sh's ``ShPngImage::read_PNG`` stores PNG row ``y`` (top row
first) at ``data[y·width + x]`` and uploads that memory unchanged, so the first PNG
row is at t ≈ 0 and ``s`` runs along a row: the image array is used **as is**
(row = t, column = s), no flip. The satin itself cannot confirm or refute this: both
its maps are mirror-symmetric under a row flip (and a column flip) to within 2–3
byte levels, while the transpose differs by up to 209 levels — so s and t are
distinguishable (the anisotropy is real) but t and 1 − t are not. Read this way,
log f of the satin correlates (r ≈ 0.66) with a Poulin–Fournier satin whose fibres
run along x, and anti-correlates (r ≈ −0.56) with it turned by 90°: the s ↔ x ↔
column assignment is consistent.

Frame caveat: Sh's vertex shaders build the local frame as (t, t×n, n); with a
right-handed (tangent, bitangent = n×t, normal) frame that is y_Sh = −y. A material
whose maps are not mirror-symmetric in t would render mirrored relative to the Sh
demo; pass ``sh_frame=True`` to reproduce the Sh demo exactly (it flips the rows).

Flags 1 and 2 are best-effort (no such file is at hand to check against): flag 1
opens as :class:`ShmediaBRDF` — the p·q·p product, with the extra h-map kept in
``.specular`` and added as ``specular_weight · s(h)`` only if that weight is set
(the Sh garnet-red demo adds ``specular · stex(h)`` outside α, from a generic
``brdfs/specular.png`` with a user slider, default 0.5; how the database meant its
own h-map to be weighted is not documented); flag 2 opens as the one-factor model
``α·s(h)``. A flag-1 model saved as ``.bfac`` keeps the product only.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..directions.spherical import half_vector
from ..errors import FileFormatError
from ..factor.layout import Layout
from ..factor.maps import ParabolicMap
from ..factor.model import FactoredBRDF
from ..factor.texture import sample_texture
from ..registry import Format, FormatOption

#: layout of a specular-only (flag 2) material: one h-map
SPECULAR_LAYOUT = Layout("s", (("h", 0),), ("s",))
_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


class ShmediaBRDF(FactoredBRDF):
    """A database material with an extra specular h-map (type flag 1).

    ``f = α·p(ωi)·q(h)·p(ωo) + specular_weight · s(h)``; ``specular_weight`` is 0
    unless set, so by default this is the plain factored product.
    """

    def __init__(self, *args, specular=None, specular_weight: float = 0.0, **kw):
        super().__init__(*args, **kw)
        self.specular = None if specular is None else np.asarray(specular, dtype=np.float64)
        self.specular_weight = float(specular_weight)

    def _eval(self, wi, wo):
        f = super()._eval(wi, wo)
        if self.specular is not None and self.specular_weight != 0.0:
            st = self.maps[0].forward(half_vector(wi, wo))
            f = f + self.specular_weight * sample_texture(self.specular, st)
        return f


def read_png(path: Path, shape=None) -> np.ndarray:
    """An 8-bit PNG as an ``(H, W, 3)`` float64 array of byte/255 (grey promoted to RGB).

    Raises FileFormatError if absent, unreadable, not 8-bit, or not of ``shape`` (H, W).
    """
    from PIL import Image, UnidentifiedImageError

    if not path.is_file():
        raise FileFormatError(path, "missing texture file")
    try:
        with Image.open(path) as im:
            im.load()
            mode = im.mode
            if mode not in ("L", "RGB", "RGBA", "P", "LA"):
                raise FileFormatError(path, f"PNG mode {mode!r} is not 8-bit grey or RGB")
            a = np.asarray(im.convert("RGB"), dtype=np.uint8)
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise FileFormatError(path, f"not a readable PNG ({exc})") from None
    if a.ndim != 3 or a.shape[0] < 2 or a.shape[1] < 2:
        raise FileFormatError(path, f"texture of shape {a.shape} is too small")
    if shape is not None and a.shape[:2] != tuple(shape):
        raise FileFormatError(path, f"texture is {a.shape[1]}×{a.shape[0]}, expected "
                                    f"{shape[1]}×{shape[0]} like its companion map")
    return a.astype(np.float64) / 255.0


def _check_alpha(path, alpha) -> np.ndarray:
    a = np.asarray(alpha, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise FileFormatError(path, f"alpha must be 3 positive finite numbers, got {a.tolist()}")
    return a


def parse_txt(path: Path) -> dict:
    """Parse a database ``NAME.txt``; returns name, flag, alpha, line4 (or None)."""
    try:
        text = path.read_text(encoding="latin-1")
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror})") from None
    lines = [ln.strip() for ln in text.splitlines()]
    while lines and not lines[-1]:
        lines.pop()
    if len(lines) < 3:
        raise FileFormatError(path, f"expected at least 3 lines (name, type flag, alpha R G B), "
                                    f"got {len(lines)}")
    if lines[1] not in ("0", "1", "2"):
        raise FileFormatError(path, f"line 2: type flag must be 0, 1 or 2, got {lines[1]!r}")
    nums = lines[2].split()
    if len(nums) != 3 or not all(re.fullmatch(_FLOAT, v) for v in nums):
        raise FileFormatError(path, f"line 3: expected 'alpha_R alpha_G alpha_B', got {lines[2]!r}")
    line4 = None
    if len(lines) >= 4 and lines[3]:
        if not re.fullmatch(_FLOAT, lines[3]):
            raise FileFormatError(path, f"line 4: expected a number, got {lines[3]!r}")
        line4 = float(lines[3])
    return {"name": lines[0], "flag": int(lines[1]),
            "alpha": _check_alpha(path, [float(v) for v in nums]), "line4": line4}


def _maybe_flip(t, sh_frame):
    return t[::-1].copy() if sh_frame else t


def open_txt(path, *, sh_frame: bool = False) -> FactoredBRDF:
    """Open a database material from its ``NAME.txt`` (see the module docstring)."""
    path = Path(path)
    info = parse_txt(path)
    stem = path.with_suffix("")
    tex = lambda k: Path(f"{stem}_{k}.png")  # noqa: E731
    flag = info["flag"]
    meta = {"source": str(path), "format": "shmedia2001", "layout_2001": "database",
            "type_flag": flag, "line4": info["line4"], "sh_frame": bool(sh_frame),
            "quantization": "8-bit PNG (byte/255)"}
    if flag == 2:
        spath = tex(2) if tex(2).is_file() else tex(0)
        s = _maybe_flip(read_png(spath), sh_frame)
        meta["files"] = [str(spath)]
        return FactoredBRDF([s], info["alpha"], layout=SPECULAR_LAYOUT, maps=ParabolicMap(),
                            meta=meta, name=info["name"])
    p = read_png(tex(0))
    q = read_png(tex(1), p.shape[:2])
    p, q = _maybe_flip(p, sh_frame), _maybe_flip(q, sh_frame)
    meta["files"] = [str(tex(0)), str(tex(1))]
    if flag == 1:
        s = _maybe_flip(read_png(tex(2)), sh_frame)
        meta["files"].append(str(tex(2)))
        return ShmediaBRDF([p, q], info["alpha"], layout="pqp", maps=ParabolicMap(), meta=meta,
                           name=info["name"], specular=s)
    return FactoredBRDF([p, q], info["alpha"], layout="pqp", maps=ParabolicMap(), meta=meta,
                        name=info["name"])


def _old_names(folder: Path) -> list:
    """Names NAME with NAMEp.png and NAMEq.png in *folder* (older layout)."""
    out = []
    for f in sorted(folder.glob("*p.png")):
        name = f.name[:-len("p.png")]
        if name and (folder / f"{name}q.png").is_file():
            out.append(name)
    return out


def _txt_names(folder: Path) -> list:
    return [f.stem for f in sorted(folder.glob("*.txt"))
            if (folder / f"{f.stem}_0.png").is_file() and _looks_like_txt(f)]


def open_old(folder, name: str | None = None, *, sh_frame: bool = False) -> FactoredBRDF:
    """Open the older layout: ``NAMEp.png``, ``NAMEq.png`` and ``alpha`` in *folder*."""
    folder = Path(folder)
    names = _old_names(folder)
    if name is None:
        if len(names) != 1:
            raise FileFormatError(folder, f"expected one NAMEp.png/NAMEq.png pair, found "
                                          f"{names or 'none'}")
        name = names[0]
    elif name not in names:
        raise FileFormatError(folder, f"no {name}p.png/{name}q.png pair (found: {names or 'none'})")
    apath = folder / "alpha"
    if not apath.is_file():
        raise FileFormatError(apath, "missing alpha file (α for R, G, B, one a line)")
    try:
        vals = apath.read_text(encoding="latin-1").split()
    except OSError as exc:
        raise FileFormatError(apath, f"cannot read ({exc.strerror})") from None
    if len(vals) != 3 or not all(re.fullmatch(_FLOAT, v) for v in vals):
        raise FileFormatError(apath, f"expected 3 numbers (α for R, G, B), got {vals[:6]}")
    alpha = _check_alpha(apath, [float(v) for v in vals])
    p = read_png(folder / f"{name}p.png")
    q = read_png(folder / f"{name}q.png", p.shape[:2])
    meta = {"source": str(folder), "format": "shmedia2001", "layout_2001": "older (p, q, alpha)",
            "files": [str(folder / f"{name}p.png"), str(folder / f"{name}q.png"), str(apath)],
            "sh_frame": bool(sh_frame), "quantization": "8-bit PNG (byte/255)"}
    return FactoredBRDF([_maybe_flip(p, sh_frame), _maybe_flip(q, sh_frame)], alpha, layout="pqp",
                        maps=ParabolicMap(), meta=meta, name=name)


def open_shmedia(path, member: str | None = None, *, sh_frame: bool = False) -> FactoredBRDF:
    """Open a material: a ``NAME.txt``, or a folder (one material, or pick with *member*)."""
    path = Path(path)
    if path.is_file():
        if member:
            raise FileFormatError(path, f"a NAME.txt holds one material; no member {member!r}")
        return open_txt(path, sh_frame=sh_frame)
    if not path.is_dir():
        raise FileFormatError(path, "no such file or folder")
    old, txt = _old_names(path), _txt_names(path)
    if member is not None:
        if member in txt:
            return open_txt(path / f"{member}.txt", sh_frame=sh_frame)
        if member in old:
            return open_old(path, member, sh_frame=sh_frame)
        raise FileFormatError(path, f"no material {member!r} (has: {', '.join(txt + old) or 'none'})")
    if old and (path / "alpha").is_file() and len(old) == 1 and not txt:
        return open_old(path, old[0], sh_frame=sh_frame)
    if len(txt) == 1 and not old:
        return open_txt(path / f"{txt[0]}.txt", sh_frame=sh_frame)
    if old and (path / "alpha").is_file() and len(old) == 1:
        return open_old(path, old[0], sh_frame=sh_frame)
    raise FileFormatError(path, f"folder holds {len(txt) + len(old)} materials; pick one with "
                                f"FOLDER#NAME (has: {', '.join(txt + old) or 'none'})")


def members(path) -> list:
    path = Path(path)
    if path.is_dir():
        return _txt_names(path) + _old_names(path)
    return [path.stem]


def _looks_like_txt(path: Path, head: bytes | None = None) -> bool:
    try:
        if head is None:
            with open(path, "rb") as fh:
                head = fh.read(512)
        lines = head.decode("latin-1").splitlines()
        return (len(lines) >= 3 and lines[1].strip() in ("0", "1", "2")
                and len(lines[2].split()) == 3
                and all(re.fullmatch(_FLOAT, v) for v in lines[2].split()))
    except Exception:
        return False


def _sniff(path: Path, head: bytes) -> bool:
    if path.is_dir():
        return bool(_txt_names(path)) or ((path / "alpha").is_file() and bool(_old_names(path)))
    return (path.suffix.lower() == ".txt" and Path(f"{path.with_suffix('')}_0.png").is_file()
            and _looks_like_txt(path, head[:512]))


def _open(path: Path, member, sh_frame: str = "no"):
    return open_shmedia(path, member, sh_frame=sh_frame == "yes")


FORMATS = [Format(
    name="shmedia",
    description="2001 homomorphic-factorization database (Sh media): NAME.txt + NAME_0/1.png, "
                "or a folder with NAMEp.png, NAMEq.png, alpha",
    extensions=(".txt", "(folder)"),
    sniff=_sniff,
    open=_open,
    members=members,
    priority=5,
    options={"sh_frame": FormatOption(("no", "yes"), "no",
                                      "yes: flip the texture rows as the Sh demo does (reproduces it "
                                      "exactly); no: brdfactor's frame")},
    reference="McCool, Ang & Ahmad, Homomorphic Factorization of BRDFs for High-Performance "
              "Rendering, SIGGRAPH 2001 (Sh media, University of Waterloo CGL)",
)]
