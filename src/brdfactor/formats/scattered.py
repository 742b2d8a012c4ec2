r"""Generic scattered BRDF measurements: ``.npz`` arrays or a CSV table.

Any set of measured ``(wi, wo, f)`` triples (a gonioreflectometer run, samples exported
from another tool, a sparse subset of a dense table). The measurements are the ground
truth; :meth:`ScatteredSource.eval` elsewhere is an interpolation
(:mod:`brdfactor.formats._scattered_interp`, the same as for CURET).

``.npz`` (numpy archive; loaded without pickles)
------------------------------------------------
=========== ============ ==========================================================
key         shape        meaning
=========== ============ ==========================================================
``wi``      (N, 3)       unit directions toward the light, local frame, z > 0
``wo``      (N, 3)       unit directions toward the viewer, local frame, z > 0
``f``       (N, 3) / (N,) BRDF in sr⁻¹ (RGB, or one channel used for all three)
``weight``  (N,)         optional per-sample weight (finite, >= 0)
``name``    ()           optional string
``reciprocal``, ``isotropic`` () optional booleans (default True, False)
=========== ============ ==========================================================

Other keys are refused (a typo such as ``fr`` would otherwise go unnoticed).
:func:`write_samples_npz` writes this layout.

CSV (comma-separated, UTF-8)
----------------------------
* lines starting with ``#`` are comments; ``# unit: deg`` (or ``rad``) gives the unit
  of every angle column that does not name its own; ``# name: ...`` names the source;
  ``# isotropic: yes`` / ``# reciprocal: no`` declare properties (defaults no / yes);
* the first other line is the header; the column names (case-insensitive) are

  - directions, either as angles ``theta_i, phi_i, theta_o, phi_o`` (``theta_v`` /
    ``phi_v`` are accepted for the viewer), each optionally with its unit:
    ``theta_i[deg]``, ``phi_o[rad]``; or as vectors ``wi_x, wi_y, wi_z, wo_x, wo_y, wo_z``;
  - values: ``f`` (one channel) or ``r, g, b``;
  - optionally ``weight``; other columns are ignored;

* every following non-empty line is one measurement (``nan`` is accepted for values).

Example::

    # unit: deg
    theta_i,phi_i,theta_o,phi_o,r,g,b
    30,0,45,180,0.21,0.18,0.15

Validation (the whole file, before use): missing columns, wrong shapes, non-numbers,
NaN/inf in directions, non-unit direction vectors, directions at or below the horizon
(θ >= 90°) that carry a value, and bad weights are errors naming the file and the row.
Rows below the horizon whose values are all zero, negative or NaN — the empty cells of a
grid such as ``brdfactor directions merl`` evaluated by ``brdfactor eval`` — hold no
measurement: they are dropped and counted (``SampleSet.meta["below_horizon_dropped"]``).
NaN, negative and zero values above the horizon are kept and flagged invalid in the
validity mask (:class:`SampleSet`).
"""
from __future__ import annotations

import functools
import re
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import load_npz, savez_atomic
from ..base.source import UNIT_TOL, BRDFSource, SampleSet
from ..directions.spherical import from_spherical
from ..errors import FileFormatError, InputError
from ..registry import Format
from ._scattered_interp import ScatteredInterpolant

NPZ_KEYS = {"wi", "wo", "f", "weight", "name", "reciprocal", "isotropic"}


class ScatteredSource(BRDFSource):
    """Scattered measurements as a source (interpolated by :class:`ScatteredInterpolant`).

    Parameters
    ----------
    samples : SampleSet
        The measurements (validated).
    name : str
    reciprocal, isotropic : bool
        Declared properties (reciprocity also symmetrises the interpolant).
    k, power : int, float
        Interpolant parameters.
    """

    measured = True
    #: eval between the measurements is an interpolant, not a measurement: fits validate
    #: on held-out measurements instead (:attr:`BRDFSource.interpolates`)
    interpolates = True

    def __init__(self, samples: SampleSet, name: str = "scattered", *, reciprocal: bool = True,
                 isotropic: bool = False, k: int = 8, power: float = 2.0, path=None):
        self._samples = samples
        self.name = name
        self.reciprocal = bool(reciprocal)
        self.isotropic = bool(isotropic)
        self.path = None if path is None else str(path)
        self._interp_params = {"k": k, "power": power}

    @functools.cached_property
    def interpolant(self) -> ScatteredInterpolant:
        """The interpolant of :meth:`eval`, built when something first needs it (a k-d
        tree over every measurement: seconds for millions of them; a fit never needs it)."""
        s = self._samples
        return ScatteredInterpolant(s.wi, s.wo, s.f, s.valid, reciprocal=self.reciprocal, isotropic=self.isotropic,
                                    **self._interp_params)

    def _eval(self, wi, wo):
        return self.interpolant(wi, wo)

    def samples(self) -> SampleSet:
        return self._samples

    def info(self) -> dict:
        d = super().info()
        d.update({"format": "scattered", "interpolation": self.interpolant.describe()})
        if self.path:
            d["path"] = self.path
        return d


# -- validation shared by both layouts -----------------------------------------------
def _check_dirs(path, name: str, w, linenos=None, empty=None) -> np.ndarray:
    """*w* as float64 (N, 3) unit vectors; rows at or below the horizon are an error unless
    *empty* (N,) marks them as rows without a value (the caller drops those)."""
    def row(k):
        return f"line {linenos[k]}" if linenos is not None else f"row {k}"

    w = np.asarray(w)
    if w.ndim != 2 or w.shape[1] != 3:
        raise FileFormatError(path, f"{name} must have shape (N, 3), got {w.shape}")
    if not np.issubdtype(w.dtype, np.number) or np.iscomplexobj(w):
        raise FileFormatError(path, f"{name} must be real numbers, got dtype {w.dtype}")
    w = w.astype(np.float64, copy=False)
    bad = None if np.isfinite(w).all() else ~np.isfinite(w).all(axis=1)  # the row test only on failure
    if bad is not None:
        raise FileFormatError(path, f"{name} {row(int(np.flatnonzero(bad)[0]))}: NaN or inf "
                                    f"({int(bad.sum())} rows)")
    norm = np.sqrt(np.einsum("ij,ij->i", w, w))
    off = np.abs(norm - 1.0) > UNIT_TOL
    if off.any():
        k = int(np.flatnonzero(off)[0])
        raise FileFormatError(path, f"{name} {row(k)}: not a unit vector (length {norm[k]:.6g}; "
                                    f"{int(off.sum())} such rows)")
    below = w[:, 2] <= 0
    if empty is not None:
        below &= ~empty
    if below.any():
        k = int(np.flatnonzero(below)[0])
        raise FileFormatError(path, f"{name} {row(k)}: at or below the horizon (z = {w[k, 2]:.6g}; "
                                    f"{int(below.sum())} such rows)")
    return w


#: rows from which make_samples checks and gathers wi and wo in two threads
PARALLEL_ROWS = 1 << 17


def make_samples(path, wi, wo, f, weight=None, linenos=None) -> SampleSet:
    """Validate arrays read from *path* and build the :class:`SampleSet`.

    ``linenos`` (CSV) maps rows to file lines for the messages.
    """
    wi, wo, f = np.asarray(wi), np.asarray(wo), np.asarray(f)
    for name, w in (("wi", wi), ("wo", wo)):
        if w.ndim != 2 or w.shape[1] != 3:
            raise FileFormatError(path, f"{name} must have shape (N, 3), got {w.shape}")
    n = wi.shape[0]
    if wo.shape[0] != n:
        raise FileFormatError(path, f"wi has {n} rows but wo has {wo.shape[0]}")
    if f.shape not in ((n,), (n, 3)):
        raise FileFormatError(path, f"f must have shape ({n},) or ({n}, 3), got {f.shape}")
    if not np.issubdtype(f.dtype, np.number) or np.iscomplexobj(f):
        raise FileFormatError(path, f"f must be real numbers, got dtype {f.dtype}")
    fv = f.reshape(n, -1)
    with np.errstate(invalid="ignore"):  # no usable value in any channel (column by column: fast)
        empty = ~np.logical_or.reduce([(col > 0) & (col < np.inf) for col in fv.T])
    # wi and wo checked (and their rows gathered below) two at a time: numpy releases the GIL
    pool = ThreadPoolExecutor(2) if len(wi) >= PARALLEL_ROWS else None
    try:
        wi, wo = _map(pool, lambda nw: _check_dirs(path, nw[0], nw[1], linenos, empty), (("wi", wi), ("wo", wo)))
        return _sample_set(path, pool, wi, wo, f, empty, weight)
    finally:
        if pool is not None:
            pool.shutdown()


def _map(pool, fn, items) -> list:
    return list(map(fn, items) if pool is None else pool.map(fn, items))


def _sample_set(path, pool, wi, wo, f, empty, weight) -> SampleSet:
    """The :class:`SampleSet` of validated arrays, the empty rows below the horizon dropped."""
    n = wi.shape[0]
    if n == 0:
        raise FileFormatError(path, "no samples")
    if weight is not None:
        weight = np.asarray(weight)
        if weight.shape != (n,) or not np.issubdtype(weight.dtype, np.number):
            raise FileFormatError(path, f"weight must be ({n},) numbers, got {weight.shape} {weight.dtype}")
        weight = weight.astype(np.float64)
        bad = ~np.isfinite(weight) | (weight < 0)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise FileFormatError(path, f"weight row {k}: {weight[k]!r} (weights must be finite and >= 0)")
    drop = empty & ((wi[:, 2] <= 0) | (wo[:, 2] <= 0))
    n_drop = int(np.count_nonzero(drop))
    if n_drop:
        keep = ~drop
        if not keep.any():
            raise FileFormatError(path, f"no samples above the horizon (all {n} rows are at or below it)")
        rows = np.flatnonzero(keep)  # row gathers: np.take is faster than boolean indexing
        wi, wo, f = _map(pool, lambda a: np.take(a, rows, axis=0), (wi, wo, f))
        weight = None if weight is None else weight[rows]
    return SampleSet(wi, wo, f, weight=weight,
                     meta={"below_horizon_dropped": n_drop} if n_drop else {})


# -- npz --------------------------------------------------------------------------------
def _scalar(path, z, key, kind, default):
    if key not in z:
        return default
    a = z[key]
    if a.shape != ():
        raise FileFormatError(path, f"{key} must be a scalar, got shape {a.shape}")
    return kind(a.item())


def read_npz(path) -> ScatteredSource:
    """Read the ``.npz`` layout of the module docstring, validating it whole."""
    path = Path(path)
    z = load_npz(path)
    unknown = sorted(set(z) - NPZ_KEYS)
    if unknown:
        raise FileFormatError(path, f"unknown arrays {unknown}; allowed: {sorted(NPZ_KEYS)}")
    missing = [k for k in ("wi", "wo", "f") if k not in z]
    if missing:
        raise FileFormatError(path, f"missing arrays {missing} (need wi, wo, f)")
    s = make_samples(path, z["wi"], z["wo"], z["f"], z.get("weight"))
    return ScatteredSource(s, name=_scalar(path, z, "name", str, path.stem),
                           reciprocal=_scalar(path, z, "reciprocal", bool, True),
                           isotropic=_scalar(path, z, "isotropic", bool, False), path=path)


def write_samples_npz(path, wi, wo, f, weight=None, *, name=None, reciprocal=None,
                      isotropic=None) -> Path:
    """Write scattered samples in the ``.npz`` layout, atomically (no pickles).

    Parameters
    ----------
    wi, wo : (N, 3) array
        Unit directions (light, viewer), above the horizon.
    f : (N, 3) or (N,) array
        BRDF values in sr⁻¹ (NaN/negative/zero are kept; they read back as invalid).
    weight : (N,) array, optional
    """
    path = Path(path)
    try:
        s = make_samples(path, wi, wo, f, weight)
    except FileFormatError as exc:
        raise InputError(f"write_samples_npz: {exc.problem}") from None
    arrays = {"wi": s.wi, "wo": s.wo, "f": np.asarray(f, dtype=np.float64)}
    if weight is not None:
        arrays["weight"] = s.weight
    if name is not None:
        arrays["name"] = np.array(str(name))
    if reciprocal is not None:
        arrays["reciprocal"] = np.array(bool(reciprocal))
    if isotropic is not None:
        arrays["isotropic"] = np.array(bool(isotropic))
    savez_atomic(path, **arrays)
    return path


# -- csv --------------------------------------------------------------------------------
_COL = re.compile(r"^\s*([A-Za-z_]+)\s*(?:\[\s*([A-Za-z]+)\s*\])?\s*$")
_UNITS = {"deg": np.pi / 180, "degree": np.pi / 180, "degrees": np.pi / 180,
          "rad": 1.0, "radian": 1.0, "radians": 1.0}
_ANGLES = {"theta_i": "theta_i", "phi_i": "phi_i", "theta_o": "theta_o", "phi_o": "phi_o",
           "theta_v": "theta_o", "phi_v": "phi_o"}
_VECTORS = ("wi_x", "wi_y", "wi_z", "wo_x", "wo_y", "wo_z")


_ANGLE_COLS = ("theta_i", "phi_i", "theta_o", "phi_o")
_FLAG_WORDS = ("yes", "no", "true", "false", "1", "0")


@dataclass
class _CsvLines:
    """A CSV file split into its parts: ``# key: value`` settings, the header line and
    the data rows (each with its line number)."""

    unit: str | None
    name: str
    flags: dict
    header: tuple | None = None  # (line number, [column names])
    rows: list = field(default_factory=list)
    linenos: list = field(default_factory=list)


def read_csv(path) -> ScatteredSource:
    """Read the CSV layout of the module docstring, validating it whole."""
    path = Path(path)
    lines = _split_csv(path, _read_text(path))
    if lines.header is None:
        raise FileFormatError(path, "no header line (e.g. theta_i,phi_i,theta_o,phi_o,f)")
    cols, units = _header_columns(path, *lines.header)
    dir_cols, val_cols = _csv_columns(path, lines, cols, units)
    use = dir_cols + val_cols + (["weight"] if "weight" in cols else [])
    data = _csv_numbers(path, lines, cols, use)
    d = {k: data[:, i] for i, k in enumerate(use)}
    if dir_cols == list(_VECTORS):
        wi = np.stack([d["wi_x"], d["wi_y"], d["wi_z"]], axis=1)
        wo = np.stack([d["wo_x"], d["wo_y"], d["wo_z"]], axis=1)
    else:
        wi, wo = _csv_angles(path, d, units, lines)
    f = np.stack([d[c] for c in val_cols], axis=1) if len(val_cols) == 3 else d["f"]
    s = make_samples(path, wi, wo, f, d.get("weight"), lines.linenos)
    return ScatteredSource(s, name=lines.name, path=path, **lines.flags)


def _read_text(path: Path) -> str:
    try:
        return path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise FileFormatError(path, f"not UTF-8 text (byte {exc.start})") from None


def _split_csv(path: Path, text: str) -> _CsvLines:
    """Comments (and the settings in them), the header and the data rows of *text*."""
    out = _CsvLines(unit=None, name=path.stem, flags={"isotropic": False, "reciprocal": True})
    for lineno, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            _csv_setting(path, lineno, s, out)
        elif out.header is None:
            out.header = (lineno, [c.strip() for c in s.split(",")])
        else:
            out.rows.append(s.split(","))
            out.linenos.append(lineno)
    return out


def _csv_setting(path: Path, lineno: int, s: str, out: _CsvLines):
    """Apply a ``# unit|name|isotropic|reciprocal: value`` comment line to *out*."""
    m = re.match(r"#\s*(unit|name|isotropic|reciprocal)\s*:\s*(.*?)\s*$", s, re.I)
    if not m:
        return
    key = m.group(1).lower()
    if key in out.flags:
        word = m.group(2).lower()
        if word not in _FLAG_WORDS:
            raise FileFormatError(path, f"line {lineno}: {m.group(1)} must be yes or no, "
                                        f"got {m.group(2)!r}")
        out.flags[key] = word in ("yes", "true", "1")
    elif key == "unit":
        out.unit = m.group(2).lower()
        if out.unit not in _UNITS:
            raise FileFormatError(path, f"line {lineno}: unknown unit {m.group(2)!r} (use deg or rad)")
    else:
        out.name = m.group(2)


def _header_columns(path: Path, lineno: int, names: list):
    """``(cols, units)``: column key -> position, and key -> unit where the header names one."""
    cols, units = {}, {}
    for pos, raw in enumerate(names):
        m = _COL.match(raw)
        if not m:
            raise FileFormatError(path, f"line {lineno}: column name {raw!r} not understood")
        key = m.group(1).lower()
        key = _ANGLES.get(key, key)
        if key in cols:
            raise FileFormatError(path, f"line {lineno}: column {key!r} given twice")
        cols[key] = pos
        if m.group(2):
            u = m.group(2).lower()
            if u not in _UNITS:
                raise FileFormatError(path, f"line {lineno}: unknown unit [{m.group(2)}] (use deg or rad)")
            units[key] = u
    return cols, units


def _csv_columns(path: Path, lines: _CsvLines, cols: dict, units: dict):
    """``(direction columns, value columns)`` of the header, checked complete."""
    have = ", ".join(lines.header[1])
    if all(c in cols for c in _VECTORS):
        dir_cols = list(_VECTORS)
    else:
        missing = [c for c in _ANGLE_COLS if c not in cols]
        if missing:
            raise FileFormatError(path, f"missing column(s) {', '.join(missing)} (have: {have}); "
                                        "give theta_i,phi_i,theta_o,phi_o or wi_x..wo_z")
        dir_cols = list(_ANGLE_COLS)
        nounit = [c for c in _ANGLE_COLS if c not in units and lines.unit is None]
        if nounit:
            raise FileFormatError(path, f"no angle unit for {', '.join(nounit)}: write e.g. "
                                        "theta_i[deg] in the header or a '# unit: deg' line")
    if "f" in cols:
        val_cols = ["f"]
    elif all(c in cols for c in ("r", "g", "b")):
        val_cols = ["r", "g", "b"]
    else:
        raise FileFormatError(path, f"missing value column(s): need f or r,g,b (have: {have})")
    return dir_cols, val_cols


def _csv_numbers(path: Path, lines: _CsvLines, cols: dict, use: list) -> np.ndarray:
    """``(rows, len(use))`` float array of the columns *use* of every data row."""
    width = len(lines.header[1])
    data = np.empty((len(lines.rows), len(use)))
    for r, (fields, lineno) in enumerate(zip(lines.rows, lines.linenos)):
        if len(fields) != width:
            raise FileFormatError(path, f"line {lineno}: {len(fields)} fields, header has {width}")
        for c, key in enumerate(use):
            try:
                data[r, c] = float(fields[cols[key]])
            except ValueError:
                raise FileFormatError(path, f"line {lineno}: {key} = {fields[cols[key]].strip()!r} "
                                            "is not a number") from None
    if not lines.rows:
        raise FileFormatError(path, "no data rows after the header")
    return data


def _csv_angles(path: Path, d: dict, units: dict, lines: _CsvLines):
    """``(wi, wo)`` from the angle columns *d*, checked finite and above the horizon."""
    linenos = lines.linenos
    rad = {c: d[c] * _UNITS[units.get(c, lines.unit)] for c in _ANGLE_COLS}
    for c in _ANGLE_COLS:
        bad = ~np.isfinite(rad[c])
        if bad.any():
            raise FileFormatError(path, f"line {linenos[int(np.flatnonzero(bad)[0])]}: {c} is NaN or inf")
    for c in ("theta_i", "theta_o"):
        bad = (rad[c] < 0) | (rad[c] >= np.pi / 2)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise FileFormatError(path, f"line {linenos[k]}: {c} = {d[c][k]:g} is not in [0, 90) "
                                        "degrees (below the horizon?)")
    return (from_spherical(rad["theta_i"], rad["phi_i"]),
            from_spherical(rad["theta_o"], rad["phi_o"]))


# -- registry hooks -------------------------------------------------------------------
def _sniff_npz(path: Path, head: bytes) -> bool:
    if not path.is_file() or not head.startswith(b"PK"):
        return False
    try:
        with zipfile.ZipFile(path) as zf:
            names = {n[:-4] for n in zf.namelist() if n.endswith(".npy")}
    except (zipfile.BadZipFile, OSError):
        return False
    return {"wi", "wo", "f"} <= names


def _sniff_csv(path: Path, head: bytes) -> bool:
    if not path.is_file():
        return False
    try:
        text = head.decode("utf-8-sig")
    except UnicodeDecodeError:
        return False
    for line in text.splitlines():
        s = line.strip().lower()
        if not s or s.startswith("#"):
            continue
        names = {_COL.match(c).group(1) if _COL.match(c) else c.strip() for c in s.split(",")}
        return bool(names & {"theta_i", "wi_x"}) or path.suffix.lower() == ".csv"
    return path.suffix.lower() == ".csv"


FORMATS = [
    Format(name="samples-npz",
           description="scattered measurements, .npz with wi, wo, f (N,3)/(N,), optional weight",
           extensions=(".npz",), sniff=_sniff_npz, open=lambda path, member: read_npz(path),
           priority=1, magic=(b"PK\x03\x04", b"PK\x05\x06"), reference="brdfactor scattered-sample layout"),
    Format(name="samples-csv",
           description="scattered measurements, CSV theta_i,phi_i,theta_o,phi_o[,unit],f or r,g,b",
           extensions=(".csv",), sniff=_sniff_csv, open=lambda path, member: read_csv(path),
           reference="brdfactor scattered-sample layout"),
]

__all__ = ["ScatteredSource", "read_npz", "read_csv", "write_samples_npz", "make_samples"]
