r"""MERL ``.binary`` isotropic BRDF tables: read, evaluate, write.

W. Matusik, H. Pfister, M. Brand, L. McMillan, "A Data-Driven Reflectance Model",
ACM Transactions on Graphics 22(3) (SIGGRAPH 2003), 759–769. The layout follows the
authors' reference reader ``BRDFRead.cpp``.

File layout (little-endian; byte-swapped files are recognised by their header and read too)
-------------------------------------------------------------------------------------------
* header: three ``int32`` — the table dimensions ``(90, 90, 180)`` = (θh, θd, φd) bins;
* then ``3 × 1 458 000`` ``float64``, **channel-major** (all red, then green, then blue),
  each channel in cell order ``index = φd_bin + 180·θd_bin + 180·90·θh_bin``.

Stored values times the channel scales ``(1/1500, 1.15/1500, 1.66/1500)`` are the BRDF in
sr⁻¹. A negative (or non-finite) stored value marks a cell without a measurement.

Coordinates and bins
--------------------
The Rusinkiewicz half/difference angles (see :mod:`brdfactor.directions.rusinkiewicz`),
with :math:`\phi_d` folded into :math:`[0, \pi)` by reciprocity
(:math:`\phi_d < 0 \to \phi_d + \pi`), give the continuous bin coordinates

.. math:: u = 90\sqrt{\theta_h / (\pi/2)}, \quad v = 90\,\theta_d / (\pi/2), \quad
          w = 180\,\phi_d / \pi ,

and cell ``(i, j, k)`` covers :math:`[i, i+1) \times [j, j+1) \times [k, k+1)`; its
centre is :math:`(i+\tfrac12, j+\tfrac12, k+\tfrac12)` (the grid of
:func:`brdfactor.directions.merl_grid`).

Lookup rules (``interpolation=``)
---------------------------------
``"nearest"`` — the reference rule of ``BRDFRead.cpp``: ``floor`` of each coordinate,
clamped to the table (θh below 0 gives bin 0). A cell without a measurement gives 0.

``"trilinear"`` (default) — trilinear interpolation between the eight cell centres
around :math:`(u-\tfrac12, v-\tfrac12, w-\tfrac12)`. In θh and θd the coordinate is
clamped to the outermost centres (constant beyond them); in φd it is **periodic** with
period 180 bins (= π), because an isotropic reciprocal BRDF satisfies
:math:`f(\theta_h, \theta_d, \phi_d) = f(\theta_h, \theta_d, \phi_d + \pi)`, so the
centre at 179.5 bins neighbours the one at 0.5 bins. Cells without a measurement are
left out and the weights of the others renormalised, per channel; where none of the
eight has a measurement the value is 0. At cell centres both rules return the stored
value; the trilinear rule is continuous wherever all eight neighbours are measured.

Zero stored values are valid for evaluation, but, like negative and NaN ones, are
flagged invalid in :meth:`MERLSource.samples` (they cannot be fitted in log space).

Both rules are vectorised numpy; evaluating 1 458 000 pairs takes about 0.25 s
(nearest) and 0.6 s (trilinear) on two cores.

Writing
-------
:func:`write_merl` writes any source (tabulated at the cell centres; cells whose centre
pair is below the horizon are written as -1, "no measurement") or a table of BRDF
values, dividing by the channel scales, atomically.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from .._io import atomic_path
from .._progress import progress_iter
from ..base.source import BRDFSource, SampleSet
from ..directions import merl_grid
from ..errors import FileFormatError, InputError, unknown_choice
from ..registry import Format, FormatOption

N_TH, N_TD, N_PD = 90, 90, 180
N_CELLS = N_TH * N_TD * N_PD            # 1 458 000
HEADER = np.array([N_TH, N_TD, N_PD], dtype="<i4").tobytes()
HEADER_BE = np.array([N_TH, N_TD, N_PD], dtype=">i4").tobytes()   # byte-swapped copies
FILE_SIZE = 12 + 8 * 3 * N_CELLS        # 34 992 012 bytes
#: stored value × scale = BRDF (sr⁻¹), per channel (R, G, B)
SCALES = np.array([1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0])
INTERPOLATIONS = ("trilinear", "nearest")


def half_diff_angles(wi: np.ndarray, wo: np.ndarray):
    r"""(θh, θd, φd) of ``(N, 3)`` direction pairs, φd in (-π, π].

    The same angles as :func:`brdfactor.directions.to_rusinkiewicz`, computed without
    building the rotations (faster, and with ``arctan2`` accurate near θ = 0).
    """
    wx, wy, wz = wi[:, 0], wi[:, 1], wi[:, 2]
    hx, hy, hz = wx + wo[:, 0], wy + wo[:, 1], wz + wo[:, 2]    # unnormalised h
    r2 = hx * hx + hy * hy
    inv = 1.0 / np.sqrt(r2 + hz * hz)
    hz *= inv                                                   # cos θh
    r = np.sqrt(r2) * inv                                       # sin θh
    theta_h = np.arctan2(r, hz)
    safe = r2 > 0
    rinv = np.divide(1.0, np.sqrt(r2), out=np.zeros_like(r2), where=safe)
    c = np.where(safe, hx * rinv, 1.0)      # cos φh (φh = 0 when h is the normal)
    s = hy * rinv                           # sin φh
    tx = c * wx + s * wy                    # R_z(-φh) wi
    dy = c * wy - s * wx
    dx = hz * tx - r * wz                   # R_y(-θh)
    dz = r * tx + hz * wz
    theta_d = np.arctan2(np.sqrt(dx * dx + dy * dy), dz)
    phi_d = np.arctan2(dy, dx)
    return theta_h, theta_d, phi_d


def bin_coordinates(theta_h, theta_d, phi_d):
    """Continuous MERL bin coordinates (u, v, w); φd folded into [0, π)."""
    u = np.sqrt(np.maximum(theta_h, 0.0) / (np.pi / 2)) * N_TH
    v = theta_d / (np.pi / 2) * N_TD
    phi = np.where(phi_d < 0, phi_d + np.pi, phi_d)
    w = phi / np.pi * N_PD
    return u, v, w


def cell_weights() -> np.ndarray:
    r"""Measure of every cell in :math:`(\omega_i, \omega_o)` space, ``(N_CELLS,)``.

    With :math:`d\omega_i\,d\omega_o = 4\cos\theta_d\, d\omega_h\, d\omega_d`
    (Rusinkiewicz 1998), integrated over φh ∈ [0, 2π) and doubled for the φd half that
    reciprocity folds away:
    :math:`W = 16\pi\,[\cos a_h - \cos b_h]\,\tfrac12[\sin^2 b_d - \sin^2 a_d]\,\Delta\phi_d`
    over the cell's edges. The weights sum to :math:`8\pi^2` over the whole table (which
    also covers pairs below the horizon), to about :math:`4\pi^2` over the cells whose
    centre is above the horizon.
    """
    eh = (np.arange(N_TH + 1) / N_TH) ** 2 * (np.pi / 2)
    ed = np.arange(N_TD + 1) * (np.pi / 2) / N_TD
    wh = np.cos(eh[:-1]) - np.cos(eh[1:])
    wd = 0.5 * (np.sin(ed[1:]) ** 2 - np.sin(ed[:-1]) ** 2)
    dphi = np.pi / N_PD
    w = 16.0 * np.pi * wh[:, None, None] * wd[None, :, None] * np.full(N_PD, dphi)[None, None, :]
    return w.ravel()


class MERLSource(BRDFSource):
    """A MERL table as a :class:`~brdfactor.base.BRDFSource`.

    Parameters
    ----------
    values : (N_CELLS, 3) array
        BRDF values in sr⁻¹ (channel scales applied), MERL cell order. Negative or
        non-finite entries mark cells without a measurement.
    name : str
    interpolation : {"trilinear", "nearest"}
        Lookup rule of :meth:`eval` (see the module docstring).
    path : str, optional
        The file it came from (for ``info()``).
    """

    isotropic = True
    reciprocal = True
    measured = True

    def __init__(self, values, name: str = "merl", interpolation: str = "trilinear", path=None):
        values = np.ascontiguousarray(values, dtype=np.float64)
        if values.shape != (N_CELLS, 3):
            raise InputError(f"MERL table must have shape ({N_CELLS}, 3), got {values.shape}")
        if interpolation not in INTERPOLATIONS:
            raise unknown_choice("MERL interpolation", interpolation, INTERPOLATIONS)
        self.values = values
        self.name = name
        self.interpolation = interpolation
        self.path = None if path is None else os.fspath(path)
        self.present = np.isfinite(values) & (values >= 0)       # has a measurement
        self._nearest = np.where(self.present, values, 0.0)
        self._cache = {}          # lazily built lookup tables / samples, shared by copies

    def _pair_table(self):
        """Per column, the complex table ``T(i,j,k) + 1j·T(i,j,k+1 mod 180)``.

        Columns are ``(r, g, b)``, plus ``(present_r, _g, _b)`` when some cells lack a
        measurement in some channels only. One random gather then fetches both φd
        corners of a column (random gathers dominate the cost of the lookup). When
        presence is the same in all channels it is instead coded in one small
        ``uint8`` table, ``present(k) + 2·present(k+1)`` (cheap, cache-resident gathers).
        """
        if "pairs" not in self._cache:
            t = self._nearest
            self._cache["code"] = None
            if not self.present.all():
                if (self.present == self.present[:, :1]).all():
                    p = self.present[:, 0].reshape(N_TH, N_TD, N_PD)
                    self._cache["code"] = (p.astype(np.uint8)
                                           + 2 * np.roll(p, -1, axis=2).astype(np.uint8)).ravel()
                else:
                    t = np.concatenate([t, self.present.astype(np.float64)], axis=1)
            grid = t.reshape(N_TH, N_TD, N_PD, -1)
            nxt = np.roll(grid, -1, axis=2)
            tables = []
            for c in range(t.shape[1]):
                z = np.empty(N_CELLS, dtype=np.complex128)
                z.real = grid[..., c].ravel()
                z.imag = nxt[..., c].ravel()
                tables.append(z)
            self._cache["pairs"] = tables
        return self._cache["pairs"]

    @classmethod
    def from_source(cls, source: BRDFSource, **kw) -> "MERLSource":
        """Tabulate any source on the MERL grid (see :func:`tabulate`)."""
        return cls(tabulate(source), name=kw.pop("name", getattr(source, "name", "merl")), **kw)

    def with_interpolation(self, interpolation: str) -> "MERLSource":
        """The same table with another lookup rule (shares the arrays)."""
        other = object.__new__(type(self))
        other.__dict__.update(self.__dict__)
        if interpolation not in INTERPOLATIONS:
            raise unknown_choice("MERL interpolation", interpolation, INTERPOLATIONS)
        other.interpolation = interpolation
        return other

    # -- evaluation -----------------------------------------------------------------
    def _eval(self, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        u, v, w = bin_coordinates(*half_diff_angles(wi, wo))
        if self.interpolation == "nearest":
            return self.lookup_nearest(u, v, w)
        return self.lookup_trilinear(u, v, w)

    def lookup_nearest(self, u, v, w) -> np.ndarray:
        """The ``BRDFRead.cpp`` rule at bin coordinates; ``(N, 3)``."""
        i = np.clip(np.floor(u), 0, N_TH - 1).astype(np.intp)
        j = np.clip(np.floor(v), 0, N_TD - 1).astype(np.intp)
        k = np.clip(np.floor(w), 0, N_PD - 1).astype(np.intp)
        return np.take(self._nearest, k + N_PD * (j + N_TD * i), axis=0)

    def lookup_trilinear(self, u, v, w) -> np.ndarray:
        """Trilinear interpolation between cell centres at bin coordinates; ``(N, 3)``."""
        pairs = self._pair_table()
        code = self._cache["code"]
        uu = np.clip(u - 0.5, 0.0, N_TH - 1.0)
        vv = np.clip(v - 0.5, 0.0, N_TD - 1.0)
        ww = w - 0.5
        i0 = np.minimum(uu.astype(np.intp), N_TH - 2)
        j0 = np.minimum(vv.astype(np.intp), N_TD - 2)
        kf = np.floor(ww)
        tu, tv, tw = uu - i0, vv - j0, ww - kf
        base = N_PD * (j0 + N_TD * i0) + kf.astype(np.intp) % N_PD
        n = u.shape[0]
        acc = np.zeros((len(pairs) + (code is not None), n))
        wz = np.empty(n, dtype=np.complex128)
        p_lo, p_hi = np.array([0.0, 1.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0, 1.0])
        for du, fu in ((0, 1.0 - tu), (1, tu)):
            for dv, fv in ((0, 1.0 - tv), (1, tv)):
                idx = base + N_PD * (dv + N_TD * du)
                fuv = fu * fv
                wz.real = fuv - fuv * tw          # weight of corner k
                wz.imag = -(fuv * tw)             # minus the weight of corner k+1
                for c, table in enumerate(pairs):
                    # Re[(T_k + i T_k+1)(w_k - i w_k+1)] = w_k T_k + w_k+1 T_k+1
                    z = np.take(table, idx)
                    z *= wz
                    acc[c] += z.real
                if code is not None:        # Σ w·present from the coded table
                    k = np.take(code, idx)
                    acc[3] += wz.real * np.take(p_lo, k)
                    acc[3] -= wz.imag * np.take(p_hi, k)
        if acc.shape[0] == 3:
            return acc.T.copy()
        num, den = acc[:3], acc[3:]
        out = np.zeros((3, n))
        np.divide(num, den, out=out, where=np.broadcast_to(den > 0, num.shape))
        return out.T.copy()

    # -- measurements ---------------------------------------------------------------
    def samples(self) -> SampleSet:
        """The native grid: cell centres above the horizon, MERL order.

        ``weight`` is the cell measure of :func:`cell_weights` (solid angle of the cell
        in (ωi, ωo) space, φh integrated); ``meta["merl_index"]`` the cell index.
        """
        if "samples" not in self._cache:
            wi, wo = merl_grid()[:2]
            up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
            idx = np.flatnonzero(up)
            self._cache["samples"] = SampleSet(
                wi[idx], wo[idx], self.values[idx], weight=cell_weights()[idx],
                meta={"merl_index": idx, "grid": "MERL 90x90x180 centres"})
        return self._cache["samples"]

    def info(self) -> dict:
        d = super().info()
        d.update({"format": "merl", "interpolation": self.interpolation,
                  "cells": N_CELLS, "cells_without_measurement": int((~self.present).any(axis=1).sum())})
        if self.path:
            d["path"] = self.path
        return d


# -- reading --------------------------------------------------------------------------
def read_merl(path, interpolation: str = "trilinear") -> MERLSource:
    """Read a MERL ``.binary`` file, validating it whole.

    Raises
    ------
    FileFormatError
        Unreadable, short header, wrong dimensions, truncated or oversized, or no
        measured cell at all.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        with open(path, "rb") as fh:
            head = fh.read(12)
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror})") from None
    if len(head) < 12:
        raise FileFormatError(path, f"truncated: expected {FILE_SIZE} bytes, got {size} "
                                    "(not even the 12-byte header)")
    order = ">" if head == HEADER_BE else "<"
    dims = tuple(int(x) for x in np.frombuffer(head, dtype=order + "i4"))
    if dims != (N_TH, N_TD, N_PD):
        raise FileFormatError(path, f"wrong header: table dimensions {dims}, expected "
                                    f"({N_TH}, {N_TD}, {N_PD}) (not a MERL isotropic .binary file)")
    if size < FILE_SIZE:
        raise FileFormatError(path, f"truncated: expected {FILE_SIZE} bytes, got {size} "
                                    f"({FILE_SIZE - size} missing)")
    if size > FILE_SIZE:
        raise FileFormatError(path, f"oversized: expected {FILE_SIZE} bytes, got {size} "
                                    f"({size - FILE_SIZE} trailing bytes)")
    try:
        data = np.fromfile(path, dtype=order + "f8", count=3 * N_CELLS, offset=12)
    except OSError as exc:
        raise FileFormatError(path, f"cannot read ({exc.strerror})") from None
    if data.size != 3 * N_CELLS:
        raise FileFormatError(path, f"truncated: read {data.size} of {3 * N_CELLS} values")
    with np.errstate(invalid="ignore", over="ignore"):   # signalling NaNs in damaged files
        values = data.reshape(3, N_CELLS).T * SCALES
    present = np.isfinite(values) & (values >= 0)
    if not present.any():
        raise FileFormatError(path, "no cell holds a measurement (every value is negative or NaN)")
    return MERLSource(values, name=path.stem, interpolation=interpolation, path=path)


# -- writing --------------------------------------------------------------------------
def tabulate(source: BRDFSource, chunk: int = 1 << 18, progress=None) -> np.ndarray:
    """Evaluate *source* at the MERL cell centres; ``(N_CELLS, 3)`` in sr⁻¹.

    Cells whose centre pair lies below the horizon get -1 ("no measurement").
    ``progress``: a progress bar over the chunks; None (default) shows one when
    stderr is a terminal.
    """
    wi, wo = merl_grid()[:2]
    up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    out = np.full((N_CELLS, 3), -1.0)
    idx = np.flatnonzero(up)
    if progress is None:  # as tqdm's disable=None: only on a terminal
        progress = not hasattr(sys.stderr, "isatty") or sys.stderr.isatty()
    for s in progress_iter(range(0, idx.size, chunk), bool(progress), desc="tabulating MERL grid",
                           unit="chunk"):
        sel = idx[s:s + chunk]
        out[sel] = source.eval(wi[sel], wo[sel], check=False)
    return out


def _as_table(table) -> np.ndarray:
    if isinstance(table, MERLSource):
        return table.values
    if isinstance(table, BRDFSource):
        return tabulate(table)
    a = np.asarray(table, dtype=np.float64)
    if a.shape == (N_CELLS, 3):
        return a
    if a.shape in ((3, N_CELLS), (3, N_TH, N_TD, N_PD)):
        return a.reshape(3, N_CELLS).T
    raise InputError(f"write_merl: a table must have shape ({N_CELLS}, 3), (3, {N_CELLS}) or "
                     f"(3, {N_TH}, {N_TD}, {N_PD}); got {a.shape}")


def write_merl(source_or_table, path) -> Path:
    """Write a MERL ``.binary`` file atomically.

    Parameters
    ----------
    source_or_table : BRDFSource or array
        A source (tabulated at the cell centres, :func:`tabulate`) or a table of BRDF
        values in sr⁻¹: ``(N_CELLS, 3)``, ``(3, N_CELLS)`` or ``(3, 90, 90, 180)``.
        Negative / NaN entries are written as they are (= no measurement).
    path : str or os.PathLike

    Returns
    -------
    Path
    """
    values = _as_table(source_or_table)
    stored = np.ascontiguousarray((values / SCALES).T, dtype="<f8")   # channel-major
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(HEADER)
            stored.tofile(fh)
    return path


def _sniff(path: Path, head: bytes) -> bool:
    if not path.is_file():
        return False
    return head[:12] in (HEADER, HEADER_BE) or path.suffix.lower() == ".binary"


def _open(path: Path, member, lookup: str = "trilinear"):
    return read_merl(path, interpolation=lookup)


FORMATS = [Format(
    name="merl",
    description="MERL isotropic BRDF table (.binary, 90x90x180 half/difference bins)",
    extensions=(".binary",),
    sniff=_sniff,
    open=_open,
    options={"lookup": FormatOption(INTERPOLATIONS, "trilinear",
                                    "table lookup: trilinear (interpolated between bin centres, "
                                    "continuous) or nearest (the bin holding the point, as MERL's "
                                    "BRDFRead.cpp)")},
    magic=(HEADER, HEADER_BE),
    reference="Matusik, Pfister, Brand, McMillan, A Data-Driven Reflectance Model, SIGGRAPH 2003",
)]

__all__ = ["MERLSource", "read_merl", "write_merl", "tabulate", "half_diff_angles",
           "bin_coordinates", "cell_weights", "SCALES", "FILE_SIZE", "N_CELLS"]
