r"""Renderer materials besides :class:`~brdfactor.factor.FactoredBRDF`.

* :class:`LambertMaterial` — plain Lambertian shading, :math:`f = \rho/\pi`, no
  texture lookup: the cheapest possible shader, the baseline of ``bench render``.
* :class:`TabulatedMaterial` — an isotropic BRDF tabulated at the MERL resolution
  (90 θh × 90 θd × 180 φd, Matusik et al., "A data-driven reflectance model",
  SIGGRAPH 2003) in one RGB 3-D texture, the alternative to a factorization a user
  would otherwise pick. :func:`tabulate` builds it from any
  :class:`~brdfactor.base.BRDFSource` on :func:`~brdfactor.directions.sampling.merl_grid`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._progress import progress_iter
from ..directions.rusinkiewicz import from_rusinkiewicz
from ..directions.sampling import merl_grid
from ..errors import InputError

#: MERL table resolution (theta_h, theta_d, phi_d)
MERL_SHAPE = (90, 90, 180)


@dataclass
class LambertMaterial:
    """Ideal diffuse material, ``f = albedo / π``.

    Attributes
    ----------
    albedo : (3,) array in [0, 1]
    """

    albedo: np.ndarray = None
    name: str = "lambert"

    def __post_init__(self):
        a = np.asarray(0.8 if self.albedo is None else self.albedo, dtype=np.float64)
        self.albedo = np.broadcast_to(a, (3,)).copy()

    @property
    def alpha(self) -> np.ndarray:
        """The constant BRDF value ρ/π (sr⁻¹)."""
        return self.albedo / np.pi

    def storage_bytes(self) -> int:
        return 12


@dataclass
class TabulatedMaterial:
    """An isotropic BRDF table ``f[θh index, θd index, φd index, rgb]``.

    Bin centres (the texel centres of the 3-D texture): θh = ((i+½)/Nh)² π/2,
    θd = (j+½)/Nd · π/2, φd = (k+½)/Np · π (φd folded to [0, π), assuming the MERL
    symmetry f(θd, φd) = f(θd, φd + π)). Trilinear filtering between them.

    Attributes
    ----------
    table : (Nh, Nd, Np, 3) array, values >= 0 (sr⁻¹), stored as rgba16float
    scale : (3,) multiplier applied in the shader (default 1)
    """

    table: np.ndarray
    scale: np.ndarray = None
    name: str = "tabulated"

    def __post_init__(self):
        t = np.asarray(self.table, dtype=np.float64)
        if t.ndim != 4 or t.shape[3] != 3:
            raise InputError(f"a BRDF table must have shape (n_theta_h, n_theta_d, n_phi_d, 3), got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise InputError("the BRDF table has non-finite entries")
        self.table = np.clip(t, 0.0, 65504.0)  # float16 range
        s = np.asarray(1.0 if self.scale is None else self.scale, dtype=np.float64)
        self.scale = np.broadcast_to(s, (3,)).copy()

    @property
    def alpha(self) -> np.ndarray:
        return self.scale

    def storage_bytes(self, bits: int = 16) -> int:
        """Bytes of the RGB table at *bits* per channel (the GPU texture pads to RGBA)."""
        return int(np.prod(self.table.shape)) * bits // 8


def rusinkiewicz_grid(shape=MERL_SHAPE):
    """(wi, wo) at the bin centres of a table of ``shape`` (θh, θd, φd), φh = 0,
    in table index order; for ``MERL_SHAPE`` this is ``merl_grid()``."""
    if tuple(shape) == MERL_SHAPE:
        wi, wo = merl_grid()[:2]
        return wi, wo
    nh, nd, npd = shape
    th = ((np.arange(nh) + 0.5) / nh) ** 2 * (np.pi / 2)
    td = (np.arange(nd) + 0.5) / nd * (np.pi / 2)
    pd = (np.arange(npd) + 0.5) / npd * np.pi
    TH, TD, PD = (a.ravel() for a in np.meshgrid(th, td, pd, indexing="ij"))
    return from_rusinkiewicz(TH, np.zeros_like(TH), TD, PD)


def tabulate(source, shape=MERL_SHAPE, *, chunk: int = 200_000) -> TabulatedMaterial:
    """Tabulate any BRDF source at the bin centres of a (θh, θd, φd) table.

    Directions of the grid below the horizon (θd + θh > π/2 can put ωo there) give 0,
    by the horizon rule of :meth:`BRDFSource.eval`.
    """
    wi, wo = rusinkiewicz_grid(shape)
    f = np.empty((wi.shape[0], 3))
    steps = range(0, wi.shape[0], chunk)
    for a in progress_iter(steps, len(steps) >= 4, desc=f"tabulating {getattr(source, 'name', 'brdf')}",
                           unit="chunk"):
        wa, wb = wi[a:a + chunk], wo[a:a + chunk]
        wa = wa / np.linalg.norm(wa, axis=1, keepdims=True)
        wb = wb / np.linalg.norm(wb, axis=1, keepdims=True)
        f[a:a + chunk] = source.eval(wa, wb, check=False)
    return TabulatedMaterial(f.reshape(*shape, 3), name=f"tabulated-{getattr(source, 'name', 'brdf')}")
