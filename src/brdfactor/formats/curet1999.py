r"""CURET BRDF measurements: 61 material samples × 205 light/view pairs.

K. J. Dana, B. van Ginneken, S. K. Nayar, J. J. Koenderink, "Reflectance and Texture of
Real-World Surfaces", ACM Transactions on Graphics 18(1), 1999, 1–34
(the Columbia-Utrecht Reflectance and Texture database).

Files (one folder)
------------------
``table.txt``
    205 rows ``index theta_v phi_v theta_i phi_i`` (radians): the **viewing** direction
    (θv, φv) and the **illumination** direction (θi, φi) of each measurement, in
    spherical coordinates of the sample's frame (z the normal). Here
    ``wo = (θv, φv)`` (toward the viewer) and ``wi = (θi, φi)`` (toward the light).
``abrdf.dat``
    one row per sample: the sample number (1–61) then 205 BRDF values, the mean of R, G
    and B; column ``j`` belongs to row ``j`` of ``table.txt``.
``rbrdf.dat``, ``gbrdf.dat``, ``bbrdf.dat`` (optional)
    the same for each channel; when all three are present the source is RGB, otherwise
    the mean is used for all three channels.

A spec names the folder or any of these files, and the sample after ``#``, by number or
by name (case-insensitive; spaces, ``_`` and ``-`` are equivalent):
``curet/#5``, ``curet/abrdf.dat#leather``, ``abrdf.dat#"Aluminum Foil"``.

Values are taken as the BRDF in sr⁻¹, as the database gives them. Zero and negative
values (a few, from noise) are flagged invalid in :meth:`CURETSource.samples`.
The 205 measurements are the ground truth; :meth:`eval` elsewhere is an *interpolation*
(:mod:`brdfactor.formats._scattered_interp`). CURET samples are not known to be
isotropic (corduroy, straw, wood, ...), so ``isotropic`` is False; reciprocity is assumed.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..base.source import SampleSet
from ..directions.spherical import from_spherical
from ..errors import FileFormatError, SpecError
from ..registry import Format
from .scattered import ScatteredSource

#: CURET sample names by number (the database's sample list)
SAMPLE_NAMES = {
    1: "felt", 2: "polyester", 3: "terrycloth", 4: "rough plastic", 5: "leather",
    6: "sandpaper", 7: "velvet", 8: "pebbles", 9: "frosted glass", 10: "plaster_a",
    11: "plaster_b", 12: "rough paper", 13: "artificial grass", 14: "roof shingle",
    15: "aluminum foil", 16: "cork", 17: "rough tile", 18: "rug_a", 19: "rug_b",
    20: "styrofoam", 21: "sponge", 22: "lambswool", 23: "lettuce leaf", 24: "rabbit fur",
    25: "quarry tile", 26: "loofa", 27: "insulation", 28: "crumpled paper",
    29: "polyester zoomed", 30: "plaster_b zoomed", 31: "rough paper zoomed",
    32: "roof shingle zoomed", 33: "slate_a", 34: "slate_b", 35: "painted spheres",
    36: "limestone", 37: "brick_a", 38: "ribbed paper", 39: "human skin", 40: "straw",
    41: "brick_b", 42: "corduroy", 43: "salt crystals", 44: "linen", 45: "concrete_a",
    46: "cotton", 47: "stones", 48: "brown bread", 49: "concrete_b", 50: "concrete_c",
    51: "corn husk", 52: "white bread", 53: "plant", 54: "wood_a", 55: "orange peel",
    56: "wood_b", 57: "peacock feather", 58: "tree bark", 59: "cracker_a",
    60: "cracker_b", 61: "moss",
}
#: extra accepted spellings
ALIASES = {"aluminium_foil": 15, "sample_2_zoomed": 29, "sample_11_zoomed": 30,
           "sample_12_zoomed": 31, "sample_14_zoomed": 32}
N_PAIRS = 205
DATA_FILES = ("abrdf.dat", "rbrdf.dat", "gbrdf.dat", "bbrdf.dat")


def slug(name: str) -> str:
    """Canonical member name: lower case, runs of spaces/``_``/``-`` -> ``_``."""
    return re.sub(r"[\s_\-]+", "_", name.strip().strip("'\"").lower()).strip("_")


_BY_SLUG = {slug(v): k for k, v in SAMPLE_NAMES.items()} | ALIASES


def sample_number(member: str, available=None) -> int:
    """Sample number of *member* (a positive number, ``sample05``, or a CURET name).

    A signed or non-integer number (``-1``, ``+5``, ``1.5``, ``1e3``) is refused, never
    read as another sample (the ``-`` of ``-1`` is not a word separator).
    """
    raw = str(member).strip().strip("'\"").strip()
    if re.fullmatch(r"[+\-]\s*\d+", raw) or re.fullmatch(r"[+\-]?\d*\.\d*(e[+\-]?\d+)?|[+\-]?\d+e[+\-]?\d+",
                                                     raw, re.IGNORECASE):
        raise SpecError(f"CURET sample {member!r} is not a sample number (a positive integer); "
                        f"valid choices: {_choices(available)}")
    key = slug(raw)
    m = re.fullmatch(r"(?:sample_?)?0*(\d+)", key)
    if m and len(m.group(1)) <= 6:
        num = int(m.group(1))
    elif key in _BY_SLUG:
        num = _BY_SLUG[key]
    else:
        raise SpecError(f"unknown CURET sample {_short(member)}; valid choices: {_choices(available)}")
    if available is not None and num not in available:
        raise SpecError(f"CURET sample {num} is not in this file; valid choices: {_choices(available)}")
    return num


def _short(member) -> str:
    text = str(member)
    return repr(text) if len(text) <= 60 else f"{text[:40]!r}... ({len(text)} characters)"


def _ranges(nums) -> str:
    """``[1, 2, 3, 5]`` -> ``"1-3, 5"``."""
    out, nums = [], sorted(nums)
    i = 0
    while i < len(nums):
        j = i
        while j + 1 < len(nums) and nums[j + 1] == nums[j] + 1:
            j += 1
        out.append(str(nums[i]) if i == j else f"{nums[i]}-{nums[j]}")
        i = j + 1
    return ", ".join(out)


def _choices(available) -> str:
    """``"1-61: 1 (felt), 2 (polyester), ..."``: the range of numbers, then each with its name."""
    nums = sorted(available) if available is not None else sorted(SAMPLE_NAMES)
    return f"{_ranges(nums)}: " + ", ".join(
        f"{n} ({slug(SAMPLE_NAMES[n])})" if n in SAMPLE_NAMES else str(n) for n in nums)


# -- parsing --------------------------------------------------------------------------
def _folder(path: Path) -> Path:
    return path if path.is_dir() else path.parent


def _numbers(path: Path, text: str, ncols: int | None, what: str):
    rows = []
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        fields = line.split()
        if ncols is not None and len(fields) != ncols:
            raise FileFormatError(path, f"line {lineno}: {len(fields)} fields, expected {ncols} ({what})")
        try:
            rows.append([float(x) for x in fields])
        except ValueError:
            bad = next(x for x in fields if not _is_float(x))
            raise FileFormatError(path, f"line {lineno}: {bad!r} is not a number") from None
    if not rows:
        raise FileFormatError(path, "empty file")
    return np.array(rows, dtype=np.float64)


def _is_float(x: str) -> bool:
    try:
        float(x)
        return True
    except ValueError:
        return False


def _read_text(path: Path) -> str:
    try:
        return path.read_bytes().decode("ascii")
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise FileFormatError(path, f"not an ASCII text file (byte {exc.start})") from None


def read_table(path: Path):
    """Parse ``table.txt``; returns ``wi, wo`` ``(205, 3)`` (light, viewer)."""
    t = _numbers(path, _read_text(path), 5, "index theta_v phi_v theta_i phi_i")
    if t.shape[0] != N_PAIRS:
        raise FileFormatError(path, f"{t.shape[0]} rows, expected {N_PAIRS}")
    if not np.all(np.isfinite(t)):
        raise FileFormatError(path, f"row {int(np.flatnonzero(~np.isfinite(t).all(1))[0]) + 1}: NaN or inf")
    if not np.array_equal(t[:, 0], np.arange(1, N_PAIRS + 1)):
        k = int(np.flatnonzero(t[:, 0] != np.arange(1, N_PAIRS + 1))[0])
        raise FileFormatError(path, f"row {k + 1}: index {t[k, 0]:g}, expected {k + 1}")
    for col, name in ((1, "theta_v"), (3, "theta_i")):
        bad = (t[:, col] < 0) | (t[:, col] >= np.pi / 2)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise FileFormatError(path, f"row {k + 1}: {name} = {t[k, col]:g} rad is not in "
                                        "[0, pi/2) (below the horizon)")
    for col, name in ((2, "phi_v"), (4, "phi_i")):
        bad = np.abs(t[:, col]) > np.pi + 1e-6
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise FileFormatError(path, f"row {k + 1}: {name} = {t[k, col]:g} rad is not in [-pi, pi]")
    wo = from_spherical(t[:, 1], t[:, 2])
    wi = from_spherical(t[:, 3], t[:, 4])
    return wi, wo


def read_values(path: Path) -> dict:
    """Parse a ``?brdf.dat`` file: ``{sample number: (205,) values}``."""
    a = _numbers(path, _read_text(path), 1 + N_PAIRS, f"sample number + {N_PAIRS} values")
    nums = a[:, 0]
    if not np.all((nums == np.round(nums)) & (nums >= 1)):
        k = int(np.flatnonzero(~((nums == np.round(nums)) & (nums >= 1)))[0])
        raise FileFormatError(path, f"row {k + 1}: sample number {nums[k]!r} is not a positive integer")
    nums = nums.astype(int)
    uniq, counts = np.unique(nums, return_counts=True)
    if (counts > 1).any():
        raise FileFormatError(path, f"sample {int(uniq[counts > 1][0])} appears more than once")
    return {int(n): a[k, 1:] for k, n in enumerate(nums)}


class CURETDatabase:
    """A parsed CURET folder: directions and the values of every sample."""

    def __init__(self, path):
        path = Path(path)
        folder = _folder(path)
        table = folder / "table.txt"
        if not table.is_file():
            if path.is_file():
                raise FileFormatError(path, "no table.txt (the CURET direction table) beside it, "
                                            "so not readable as a CURET data file")
            raise FileFormatError(folder, "no table.txt (the CURET direction table) in this folder")
        self.folder = folder
        self.wi, self.wo = read_table(table)
        mean = folder / "abrdf.dat"
        rgb = [folder / n for n in ("rbrdf.dat", "gbrdf.dat", "bbrdf.dat")]
        self.rgb = all(p.is_file() for p in rgb)
        if self.rgb:
            chans = [read_values(p) for p in rgb]
            keys = set(chans[0])
            for p, ch in zip(rgb[1:], chans[1:]):
                if set(ch) != keys:
                    raise FileFormatError(p, f"holds samples {sorted(set(ch) ^ keys)} that "
                                             f"{rgb[0].name} does not (or lacks them)")
            self.values = {n: np.stack([c[n] for c in chans], axis=1) for n in sorted(keys)}
        elif mean.is_file():
            self.values = {n: np.repeat(v[:, None], 3, axis=1) for n, v in read_values(mean).items()}
        else:
            raise FileFormatError(folder, "no abrdf.dat (nor rbrdf/gbrdf/bbrdf.dat) in this folder")

    def members(self) -> list:
        return [slug(SAMPLE_NAMES[n]) if n in SAMPLE_NAMES else str(n) for n in sorted(self.values)]

    def source(self, member) -> "CURETSource":
        if member is None:
            raise SpecError(
                f"{self.folder}: a CURET database holds {len(self.values)} samples; pick one with "
                f"PATH#NUMBER or PATH#NAME (e.g. {self.folder}/abrdf.dat#5 or "
                f"{self.folder}/abrdf.dat#leather); samples: {_choices(self.values)}")
        num = sample_number(str(member), self.values)
        return CURETSource(self, num)


class CURETSource(ScatteredSource):
    """One CURET sample: 205 measurements, interpolated elsewhere (the interpolating
    evaluation of :class:`~brdfactor.formats.scattered.ScatteredSource`).

    Attributes
    ----------
    number : int
        CURET sample number.
    interpolant : ScatteredInterpolant
        The documented interpolation used by :meth:`eval` away from the measurements.
    """

    def __init__(self, db: CURETDatabase, number: int, k: int = 8, power: float = 2.0):
        self.number = int(number)
        self.folder = str(db.folder)
        self.rgb = db.rgb
        label = SAMPLE_NAMES.get(self.number, f"sample {self.number}")
        f = db.values[self.number]
        samples = SampleSet(db.wi.copy(), db.wo.copy(), f.copy(),
                            meta={"curet_sample": self.number, "channels": "rgb" if db.rgb else "mean"})
        # CURET samples are not known to be isotropic (corduroy, straw, wood ...)
        super().__init__(samples, f"CURET {self.number} {label}", reciprocal=True, isotropic=False,
                         k=k, power=power)

    def info(self) -> dict:
        d = super().info()
        d.update({"format": "curet", "curet_sample": self.number, "folder": self.folder,
                  "channels": "rgb" if self.rgb else "mean of RGB (abrdf.dat)",
                  "interpolation": self.interpolant.describe()})
        return d


# -- registry hooks -------------------------------------------------------------------
def _sniff(path: Path, head: bytes) -> bool:
    folder = _folder(path)
    if path.is_dir():
        return (folder / "table.txt").is_file() and any((folder / n).is_file() for n in DATA_FILES)
    if path.name == "table.txt":
        return any((folder / n).is_file() for n in DATA_FILES)
    if path.name in DATA_FILES or path.suffix.lower() == ".dat":
        if not (folder / "table.txt").is_file():
            return path.name in DATA_FILES
        first = head.split(b"\n", 1)[0].split()
        return len(first) == 1 + N_PAIRS or path.name in DATA_FILES
    return False


def _open(path: Path, member):
    return CURETDatabase(path).source(member)


def _members(path: Path) -> list:
    return CURETDatabase(path).members()


def open_curet(path, member) -> CURETSource:
    """Open CURET sample *member* (number or name) of the folder or file *path*."""
    return _open(Path(path), member)


FORMATS = [Format(
    name="curet",
    description="CURET BRDF database (table.txt + abrdf.dat), 61 samples x 205 pairs; PATH#sample",
    extensions=(".dat", ".txt"),
    sniff=_sniff,
    open=_open,
    members=_members,
    priority=5,
    reference="Dana, van Ginneken, Nayar, Koenderink, Reflectance and Texture of Real-World "
              "Surfaces, ACM TOG 1999",
)]

__all__ = ["CURETSource", "CURETDatabase", "open_curet", "sample_number", "slug", "SAMPLE_NAMES"]
