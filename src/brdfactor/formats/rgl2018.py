r"""RGL/EPFL material database reader (``.bsdf`` tensor files, RGB variant).

J. Dupuy and W. Jakob, "An Adaptive Parameterization for Efficient Material
Acquisition and Rendering", ACM Trans. Graph. 37(6) (SIGGRAPH Asia), 2018;
data at https://rgl.epfl.ch/materials.

Each material is tabulated per incident direction :math:`(\theta_i, \phi_i)` (8 ×
1 values for the isotropic files) in a *sample space* :math:`s \in [0,1]^2` that the
visible-normal distribution (VNDF) warps onto half vectors. Evaluation follows the
reference loader (rgl-epfl/brdf-loader, ``powitacq_rgb``) and Mitsuba 3's
``measured`` plugin:

1. :math:`\omega_m = (\omega_i + \omega_o)/\lVert\omega_i + \omega_o\rVert`;
2. unit coordinates :math:`u(\theta) = \sqrt{2\theta/\pi}`,
   :math:`u(\phi) = (\phi + \pi)/2\pi`; for isotropic data :math:`\phi_m` is taken
   relative to :math:`\phi_i` (and wrapped into [0, 1));
3. :math:`s = \mathrm{VNDF}^{-1}(u_m \mid \phi_i, \theta_i)` — inversion of the
   continuous marginal-conditional warp of the bilinear VNDF table
   (:mod:`._marginal2d`), tables interpolated linearly in :math:`(\phi_i, \theta_i)`;
4. :math:`\rho_c = \max(0, \mathrm{rgb}_c(s \mid \phi_i, \theta_i))` (bilinear, same
   parameter interpolation; negatives are out-of-gamut spectra, clamped as in the
   reference loader), times :math:`D(u_m) / (4\,\sigma(u_i))` when the file's
   ``jacobian`` flag is set (NDF over projected area);
5. the tabulated quantity is :math:`f_r\cos\theta_o` (Mitsuba's ``eval`` returns
   it as is), so this reader returns :math:`\rho_c / \cos\theta_o`.

Direction convention: the tables are parameterised by the **illumination**
direction :math:`\omega_i` of the gonio-photometer (the sensor sits at
:math:`\omega_o`). Here ``wi`` is toward the light, so ``eval(wi, wo)`` uses ``wi``
as the table parameter — Mitsuba's ``eval(si.wi = wi, wo)`` divided by
``wo.z``. (Mitsuba, when rendering, passes the camera direction as ``si.wi``, i.e.
it renders the transpose.) The data is **not reciprocal**: no symmetrisation.

The file's ``luminance`` table (used only for importance sampling) is validated but
not needed here; its ``valid`` field (a packed bit mask over the RGB grid) is not
documented and is ignored, as by both reference implementations.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.source import BRDFSource, SampleSet
from ..errors import FileFormatError
from ..registry import Format
from . import _tensor_file
from ._marginal2d import Marginal2D

#: evaluation batch (bounds temporary memory; ~20 MB per batch)
CHUNK = 1 << 17
#: cosθi at or below which a tabulated incident direction counts as grazing (θi = 90°)
HORIZON = 1e-9


def theta2u(theta):
    r"""Unit coordinate of an elevation, :math:`\sqrt{2\theta/\pi}`."""
    return np.sqrt(np.maximum(theta, 0.0) * (2.0 / np.pi))


def phi2u(phi):
    r"""Unit coordinate of an azimuth, :math:`(\phi + \pi)/2\pi`."""
    return (phi + np.pi) * (0.5 / np.pi)


def _elevation(w):
    return np.arctan2(np.hypot(w[:, 0], w[:, 1]), w[:, 2])


_NEED = ("description", "phi_i", "theta_i", "sigma", "ndf", "vndf", "luminance", "rgb", "jacobian")
_TABLES = ("phi_i", "theta_i", "sigma", "ndf", "vndf", "rgb")


def _validate(path: Path, fields: dict) -> dict:
    """Check the RGL fields (presence, dtypes, shapes, values); return float64 copies."""
    _check_fields(path, fields)
    _check_shapes(path, fields)
    out = {k: fields[k].astype(np.float64) for k in _TABLES}
    _check_values(path, fields, out)
    out["jacobian"] = bool(fields["jacobian"][0])
    out["description"] = bytes(fields["description"]).decode("ascii", errors="replace").rstrip("\0")
    return out


def _check_fields(path: Path, fields: dict):
    """All fields of an RGB material present, with their dtypes."""
    if "rgb" not in fields and "spectra" in fields:
        raise FileFormatError(path, "spectral RGL material (field 'spectra'); only the RGB "
                                    "variant (*_rgb.bsdf) is supported")
    missing = [k for k in _NEED if k not in fields]
    if missing:
        raise FileFormatError(path, f"tensor_file is not an RGL material: missing field(s) "
                                    f"{', '.join(missing)}")
    kinds = {"description": "u1", "jacobian": "u1"}
    for k in _NEED:
        want = np.dtype(kinds.get(k, "<f4"))
        if fields[k].dtype != want:
            raise FileFormatError(path, f"field {k!r} has dtype {fields[k].dtype}, expected {want}")


def _check_shapes(path: Path, fields: dict):
    """The shapes of the fields, consistent with the (phi_i, theta_i) grid."""
    def shape_err(k, want):
        raise FileFormatError(path, f"field {k!r} has shape {fields[k].shape}, expected {want}")

    for k in ("description", "phi_i", "theta_i", "jacobian"):
        if fields[k].ndim != 1:
            shape_err(k, "1-D")
    n_phi, n_theta = fields["phi_i"].shape[0], fields["theta_i"].shape[0]
    if n_phi < 1 or n_theta < 1:
        raise FileFormatError(path, f"empty parameter grid (phi_i: {n_phi}, theta_i: {n_theta})")
    if fields["jacobian"].shape != (1,):
        shape_err("jacobian", "(1,)")
    for k in ("sigma", "ndf"):
        s = fields[k].shape
        if len(s) != 2 or s[0] < 2 or s[1] < 2:
            shape_err(k, "(n_phi >= 2, n_theta >= 2)")
    v = fields["vndf"].shape
    if len(v) != 4 or v[:2] != (n_phi, n_theta) or v[2] < 2 or v[3] < 2:
        shape_err("vndf", f"({n_phi}, {n_theta}, ny >= 2, nx >= 2)")
    lum = fields["luminance"].shape
    if len(lum) != 4 or lum[:2] != (n_phi, n_theta) or lum[2] != lum[3] or lum[2] < 2:
        shape_err("luminance", f"({n_phi}, {n_theta}, n, n) with n >= 2")
    r = fields["rgb"].shape
    if len(r) != 5 or r != (n_phi, n_theta, 3, lum[2], lum[3]):
        shape_err("rgb", f"({n_phi}, {n_theta}, 3, {lum[2]}, {lum[3]})")


def _check_values(path: Path, fields: dict, out: dict):
    """Finite tables, increasing angle grids in range, positive sigma, non-negative
    distributions and no all-zero vndf slice (*out*: the float64 tables)."""
    for k in _TABLES:
        bad = ~np.isfinite(out[k])
        if bad.any():
            raise FileFormatError(path, f"field {k!r} holds {int(bad.sum())} NaN/inf value(s)")
    if not np.all(np.isfinite(fields["luminance"])):
        raise FileFormatError(path, "field 'luminance' holds NaN/inf value(s)")
    for k in ("phi_i", "theta_i"):
        if np.any(np.diff(out[k]) <= 0):
            raise FileFormatError(path, f"field {k!r} is not strictly increasing: {out[k].tolist()}")
    th = out["theta_i"]
    if th[0] < -1e-6 or th[-1] > np.pi / 2 + 1e-5:
        raise FileFormatError(path, f"theta_i outside [0, pi/2] radians: {th.tolist()}")
    if np.any(out["sigma"] <= 0):
        raise FileFormatError(path, "field 'sigma' (projected area) has non-positive entries")
    for k in ("ndf", "vndf"):
        if np.any(out[k] < 0):
            raise FileFormatError(path, f"field {k!r} has negative entries")
    totals = out["vndf"].sum(axis=(2, 3))
    if np.any(totals <= 0):
        p, t = np.argwhere(totals <= 0)[0]
        raise FileFormatError(path, f"vndf slice (phi_i #{p}, theta_i #{t}) is all zero")


class RGLSource(BRDFSource):
    """A material of the RGL/EPFL database (Dupuy & Jakob 2018), RGB variant.

    Measured (``measured=True``), not reciprocal (``reciprocal=False``: the data
    is used in its measured orientation, ``wi`` = illumination). Isotropic when the
    file has at most two ``phi_i`` values (all files of the database's isotropic set);
    anisotropic files use absolute :math:`\\phi_m` and Mitsuba's symmetry reduction.

    Parameters
    ----------
    path : str or os.PathLike
        A ``*_rgb.bsdf`` file; validated whole on opening.

    Attributes
    ----------
    description : str
        The database's description of the material.
    theta_i, phi_i : (T,), (P,) float64
        Incident directions of the tables (radians).
    resolution : int
        Sample-space resolution of the RGB table (32 or 48).
    jacobian : bool
        Whether the tables are multiplied by :math:`D/(4\\sigma)`.
    """

    measured = True
    reciprocal = False
    # eval is the full interpolant of the dense measurement; the 8192 sensor positions
    # of samples() crowd the specular peak, and fits on them alone extrapolate badly
    # elsewhere (chm_mint: validation log RMSE 2.67 from them vs 0.78 from 200k pairs)
    sample_fit = False

    def __init__(self, path):
        path = Path(path)
        self.path = path
        fields = _tensor_file.read_tensor_file(path)
        f = _validate(path, fields)
        self.description = f["description"]
        self.theta_i, self.phi_i = f["theta_i"], f["phi_i"]
        self.jacobian = f["jacobian"]
        self.isotropic = len(self.phi_i) <= 2
        self.reduction = 1
        if not self.isotropic:
            self.reduction = int(np.rint(2 * np.pi / (self.phi_i[-1] - self.phi_i[0])))
            if self.reduction not in (1, 2, 4):
                raise FileFormatError(path, f"phi_i range {self.phi_i[[0, -1]].tolist()} gives an "
                                            f"unsupported symmetry reduction {self.reduction}")
        self.resolution = int(f["rgb"].shape[-1])
        stem = path.name[:-5] if path.name.endswith(".bsdf") else path.stem
        self.name = f"RGL {stem}"
        params = (self.phi_i, self.theta_i)
        try:
            self._ndf = Marginal2D(f["ndf"], normalize=False, build_cdf=False)
            self._sigma = Marginal2D(f["sigma"], normalize=False, build_cdf=False)
            self._vndf = Marginal2D(f["vndf"], params)
            self._rgb = Marginal2D(f["rgb"], params, normalize=False, build_cdf=False, channels=True)
        except ValueError as exc:  # pragma: no cover - _validate catches these first
            raise FileFormatError(path, str(exc)) from None
        self._samples = None

    # ------------------------------------------------------------------ eval
    def _reduce(self, wi, wo):
        """Mitsuba's symmetry reduction of anisotropic data: bring ``wi`` into the
        measured wedge (``y <= 0``; reduction 2 rotates by π about z, reduction 4
        mirrors x and y separately), moving ``wo`` along."""
        if self.reduction < 2:
            return wi, wo
        sy = np.where(wi[:, 1] >= 0, -1.0, 1.0)
        sx = np.where(wi[:, 0] >= 0, -1.0, 1.0) if self.reduction == 4 else sy
        m = np.stack([sx, sy, np.ones_like(sx)], axis=1)
        return wi * m, wo * m

    def _eval_rho(self, wi, wo):
        """Tabulated f·cosθo (before clamping) at above-horizon pairs; (N, 3)."""
        wi, wo = self._reduce(wi, wo)
        wm = wi + wo
        wm /= np.linalg.norm(wm, axis=1, keepdims=True)
        theta_i, phi_i = _elevation(wi), np.arctan2(wi[:, 1], wi[:, 0])
        theta_m, phi_m = _elevation(wm), np.arctan2(wm[:, 1], wm[:, 0])
        u_wi = np.stack([theta2u(theta_i), phi2u(phi_i)], axis=1)
        um_phi = phi2u(phi_m - phi_i if self.isotropic else phi_m)
        u_m = np.stack([theta2u(theta_m), um_phi - np.floor(um_phi)], axis=1)
        params = (phi_i, theta_i)
        s, _ = self._vndf.invert(u_m, params)
        rho = self._rgb.eval(s, params)
        if self.jacobian:
            rho = rho * (self._ndf.eval(u_m) / (4.0 * self._sigma.eval(u_wi)))[:, None]
        return rho

    def _eval(self, wi, wo):
        out = np.empty((wi.shape[0], 3))
        for a in range(0, wi.shape[0], CHUNK):
            b = min(a + CHUNK, wi.shape[0])
            rho = np.maximum(self._eval_rho(wi[a:b], wo[a:b]), 0.0)
            out[a:b] = rho / wo[a:b, 2:3]
        return out

    # --------------------------------------------------------------- samples
    def samples(self) -> SampleSet:
        """The measured points themselves, as (wi, wo) pairs.

        For every tabulated incident direction :math:`(\\theta_i, \\phi_i)` and every
        vertex :math:`s` of the ``n × n`` RGB grid: :math:`u_m` = forward VNDF warp of
        :math:`s` (at exactly that parameter), :math:`\\omega_m` from :math:`u_m`
        (:math:`\\phi_m` relative to :math:`\\phi_i` when isotropic),
        :math:`\\omega_o = 2(\\omega_i\\cdot\\omega_m)\\omega_m - \\omega_i`, and
        ``f = rgb(s)·D(u_m)/(4σ(u_i))/cosθo`` (raw, unclamped). These are where the
        sensor was placed (Dupuy & Jakob 2018, Sec. 5).

        ``valid`` is False where the value is not finite or ≤ 0 (out-of-gamut RGB,
        zero readings) and where ``wi`` or ``wo`` is at/below the horizon (the
        θi = 90° slice, and grid points warped past the horizon); those rows keep their
        directions, ``f`` there is 0 when the direction is below the horizon.
        ``weight`` is the solid angle each point represents, approximately (trapezoid
        weight in sample space divided by the warp's density in :math:`\\omega_o`), 0
        where invalid.

        The parameterisation is degenerate in two places, reported as is: the
        ``s_x = 0`` column (θm = 0) maps all its rows onto the same half vector, so
        those points share one (wi, wo) pair; and grid points in cells of zero VNDF
        mass collapse onto their neighbours. Elsewhere ``eval`` at a sample's
        directions returns its value (to rounding).
        """
        if self._samples is None:
            self._samples = self._build_samples()
        return self._samples

    def _build_samples(self) -> SampleSet:
        n = self.resolution
        g = np.linspace(0.0, 1.0, n)
        sx, sy = np.meshgrid(g, g, indexing="xy")  # rgb[..., y, x]
        s = np.stack([sx.ravel(), sy.ravel()], axis=1)
        e = np.ones(n)
        e[[0, -1]] = 0.5
        trap = (np.outer(e, e) / (n - 1) ** 2).ravel()
        wis, wos, fs, ws, oks = [], [], [], [], []
        rgb = self._rgb.data.reshape(len(self.phi_i), len(self.theta_i), 3, n * n)
        for p, phi in enumerate(self.phi_i):
            for t, theta in enumerate(self.theta_i):
                k = s.shape[0]
                par = (np.full(k, phi), np.full(k, theta))
                # the rgb grid lives in the sample space of the vndf warp: u_m = vndf.sample(s)
                u_m, pdf_u = self._vndf.sample(s, par)
                theta_m = u_m[:, 0] ** 2 * (np.pi / 2)
                phi_m = (2 * u_m[:, 1] - 1) * np.pi + (phi if self.isotropic else 0.0)
                wm = np.stack([np.sin(theta_m) * np.cos(phi_m), np.sin(theta_m) * np.sin(phi_m),
                               np.cos(theta_m)], axis=1)
                wi1 = np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
                wi = np.broadcast_to(wi1, (k, 3)).copy()
                wo = 2.0 * (wm @ wi1)[:, None] * wm - wi
                wo /= np.linalg.norm(wo, axis=1, keepdims=True)
                rho = rgb[p, t].T.copy()
                if self.jacobian:
                    u_wi = np.array([[theta2u(theta), phi2u(phi)]])
                    rho *= (self._ndf.eval(u_m) / (4.0 * self._sigma.eval(u_wi)))[:, None]
                up = (wo[:, 2] > 0) & (wi1[2] > HORIZON)
                with np.errstate(divide="ignore", invalid="ignore"):
                    f = np.where(up[:, None], rho / wo[:, 2:3], 0.0)
                    # density of wo: pdf_u / |d wo / d u_m| (Mitsuba's sample() Jacobian)
                    jac = np.maximum(2 * np.pi ** 2 * u_m[:, 0] * np.sin(theta_m), 1e-12) \
                        * 4.0 * (wm @ wi1)
                    pdf_wo = pdf_u / jac
                    w = np.where(up & (pdf_wo > 0), trap / pdf_wo, 0.0)
                ok = up[:, None] & np.isfinite(f) & (f > 0)
                w = np.where(ok.any(axis=1) & np.isfinite(w), w, 0.0)
                wis.append(wi), wos.append(wo), fs.append(f), ws.append(w), oks.append(ok)
        meta = {"source": "rgl", "points": "rgb grid vertices warped through the vndf",
                "grid": [len(self.phi_i), len(self.theta_i), n, n]}
        return SampleSet(np.concatenate(wis), np.concatenate(wos), np.concatenate(fs),
                         valid=np.concatenate(oks), weight=np.concatenate(ws), meta=meta)

    def info(self) -> dict:
        d = super().info()
        d.update({"format": "rgl", "file": str(self.path), "description": self.description,
                  "theta_i_deg": np.degrees(self.theta_i).round(3).tolist(),
                  "phi_i_deg": np.degrees(self.phi_i).round(3).tolist(),
                  "resolution": self.resolution, "jacobian": self.jacobian})
        return d


def _sniff(path: Path, head: bytes) -> bool:
    return path.is_file() and _tensor_file.sniff(head)


def _open(path: Path, member):
    return RGLSource(path)


FORMATS = [Format(
    name="rgl",
    description="RGL/EPFL material database, RGB .bsdf tensor files (Dupuy & Jakob 2018)",
    extensions=(".bsdf",),
    sniff=_sniff,
    magic=(_tensor_file.MAGIC,),
    open=_open,
    reference="J. Dupuy, W. Jakob, An Adaptive Parameterization for Efficient Material "
              "Acquisition and Rendering, ACM TOG 37(6), 2018",
)]
