r"""The BRDF source interface.

Conventions (the one place they are written down)
-------------------------------------------------
* Directions are unit vectors in the **local shading frame**: ``x`` the tangent,
  ``y`` the bitangent, ``z`` the surface normal.
* ``wi`` points from the surface **toward the light**, ``wo`` **toward the viewer**.
  Both lie in the upper hemisphere ``z > 0`` for a physically meaningful value.
* ``eval(wi, wo)`` returns the BRDF :math:`f_r(\omega_i, \omega_o)` in sr⁻¹ as an
  ``(N, 3)`` float64 RGB array, **without** the cosine factor
  :math:`\cos\theta_i`. Below the horizon (``wi[:, 2] <= 0`` or ``wo[:, 2] <= 0``)
  the value is 0.
* Isotropic sources depend on :math:`\phi_i - \phi_o` only; reciprocal sources
  satisfy :math:`f(\omega_i, \omega_o) = f(\omega_o, \omega_i)`.
* Measured sources expose their native measurements through :meth:`samples`, so a
  fit can use the measurements themselves instead of resampled values.
"""
from __future__ import annotations

import abc
from dataclasses import dataclass, field

import numpy as np

from .._progress import progress_bar
from ..errors import InputError

#: tolerance on | |w| - 1 | accepted as "unit"
UNIT_TOL = 1e-4
#: measured data with fewer samples than this are *scattered*: fitted and validated on
#: the measurements themselves (K-fold held out), not on fresh pairs
SCATTERED_MAX = 50_000
#: pairs per call of :func:`eval_chunked`
EVAL_CHUNK = 1 << 17


def check_directions(wi, wo=None, *, where: str = "directions"):
    """Validate direction arrays and return them as C-contiguous float64 ``(N, 3)``.

    Parameters
    ----------
    wi, wo : (N, 3) array_like
        Unit vectors. A single direction of shape ``(3,)`` is promoted to ``(1, 3)``.
    where : str
        Named in error messages (e.g. the file the directions came from).

    Raises
    ------
    InputError
        Wrong shape, mismatched lengths, NaN/inf, or vectors not of unit length.
    """
    out = []
    for name, w in (("wi", wi), ("wo", wo)):
        if w is None:
            continue
        a = np.asarray(w, dtype=np.float64)
        if a.ndim == 1 and a.shape[0] == 3:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != 3:
            raise InputError(f"{where}: {name} must have shape (N, 3), got {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = int(np.count_nonzero(~np.isfinite(a).all(axis=1)))
            raise InputError(f"{where}: {name} has {bad} rows with NaN or inf")
        norm = np.sqrt(np.einsum("ij,ij->i", a, a))
        off = np.abs(norm - 1.0) > UNIT_TOL
        if off.any():
            k = int(np.flatnonzero(off)[0])
            raise InputError(
                f"{where}: {name} has {int(off.sum())} non-unit vectors "
                f"(first at row {k}, length {norm[k]:.6g}); normalise them first")
        out.append(np.ascontiguousarray(a))
    if len(out) == 2 and out[0].shape[0] != out[1].shape[0]:
        raise InputError(f"{where}: wi has {out[0].shape[0]} rows but wo has {out[1].shape[0]}")
    return out[0] if len(out) == 1 else tuple(out)


@dataclass
class SampleSet:
    """Native measurements of a measured source.

    Attributes
    ----------
    wi, wo : (N, 3) float64
        Light and view directions (local frame, unit, upper hemisphere).
    f : (N, 3) float64
        Measured RGB BRDF values in sr⁻¹ (may hold invalid entries, see ``valid``).
    valid : (N, 3) bool
        True where ``f`` is a usable measurement: finite and > 0. Zero, negative and
        NaN measurements are *reported* here, never silently dropped or clamped.
    weight : (N,) float64 or None
        Optional per-sample weight given by the data (e.g. a solid-angle cell size).
    """

    wi: np.ndarray
    wo: np.ndarray
    f: np.ndarray
    valid: np.ndarray = None
    weight: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.f = np.asarray(self.f, dtype=np.float64)
        if self.f.ndim == 1:
            self.f = np.repeat(self.f[:, None], 3, axis=1)
        if self.valid is None:
            self.valid = np.isfinite(self.f) & (self.f > 0)
        self.valid = np.asarray(self.valid, dtype=bool)
        if self.valid.ndim == 1:
            self.valid = np.repeat(self.valid[:, None], 3, axis=1)
        n = self.wi.shape[0]
        for name in ("wo", "f", "valid"):
            if getattr(self, name).shape[0] != n:
                raise InputError(f"SampleSet: {name} has {getattr(self, name).shape[0]} rows, wi has {n}")

    def __len__(self) -> int:
        return self.wi.shape[0]

    def invalid_counts(self) -> dict:
        """Counts of unusable measurements per reason (over all channels)."""
        f = self.f
        return {
            "nan": int(np.count_nonzero(~np.isfinite(f))),
            "negative": int(np.count_nonzero(f < 0)),
            "zero": int(np.count_nonzero(f == 0)),
            "invalid_total": int(np.count_nonzero(~self.valid)),
        }


class BRDFSource(abc.ABC):
    """Anything that evaluates a BRDF: analytic models, measured tables, factor files.

    Subclasses implement :meth:`_eval` on directions that are already validated and
    strictly above the horizon; :meth:`eval` does validation and the horizon rule.

    Attributes
    ----------
    name : str
        Human-readable name ("ggx", "MERL gold-paint", ...).
    isotropic : bool
        True if the BRDF depends on :math:`\\phi_i - \\phi_o` only.
    reciprocal : bool
        True if :math:`f(\\omega_i, \\omega_o) = f(\\omega_o, \\omega_i)`.
    measured : bool
        True for sources backed by measurements (then :meth:`samples` returns them).
    sample_fit : bool
        For measured sources: True (default) when the native measurements are the
        data to fit (MERL's full grid, CURET's scattered points); False when
        :meth:`eval` is a faithful interpolant of a denser measurement than
        :meth:`samples` lists (RGL: 8192 sensor positions crowded at the specular
        peak, while the VNDF-warped tables define the BRDF everywhere). Fits then
        sample ``eval`` at random pairs and evaluations validate on fresh pairs.
    interpolates : bool
        True when :meth:`eval` away from the measurements is only an interpolant of
        scattered ones (CURET, ``.npz``/CSV sample sets): fits then validate on
        held-out measurements, never on ``eval`` at fresh pairs.
    """

    name: str = "brdf"
    isotropic: bool = True
    reciprocal: bool = True
    measured: bool = False
    sample_fit: bool = True
    interpolates: bool = False

    def eval(self, wi, wo, *, check: bool = True) -> np.ndarray:
        """Evaluate the BRDF.

        Parameters
        ----------
        wi : (N, 3) array_like
            Unit directions toward the light, local frame.
        wo : (N, 3) array_like
            Unit directions toward the viewer, local frame.
        check : bool
            Validate shapes, finiteness and unit length (skip only for trusted input).

        Returns
        -------
        f : (N, 3) float64
            RGB BRDF values in sr⁻¹, no cosine factor; 0 below the horizon.
        """
        return self._eval_above_horizon(self._eval, wi, wo, check)

    @staticmethod
    def _eval_above_horizon(fn, wi, wo, check: bool, width: int = 3) -> np.ndarray:
        """Validate (if *check*), then ``fn(wi, wo)`` ((m, *width*)) on the pairs above the
        horizon, 0 elsewhere."""
        if check:
            wi, wo = check_directions(wi, wo)
        else:
            wi = np.asarray(wi, dtype=np.float64).reshape(-1, 3)
            wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)
        up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
        if up.all():
            f = fn(wi, wo)
            if isinstance(f, np.ndarray) and f.shape == (wi.shape[0], width) and f.dtype == np.float64 \
                    and f.flags.c_contiguous and f.flags.writeable:
                return f  # a fresh array of fn's: no copy
            out = np.empty((wi.shape[0], width), dtype=np.float64)
            out[:] = f
            return out
        out = np.zeros((wi.shape[0], width), dtype=np.float64)
        if up.any():
            out[up] = fn(wi[up], wo[up])
        return out

    @abc.abstractmethod
    def _eval(self, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        """Evaluate at validated, above-horizon ``(N, 3)`` directions; return ``(N, 3)``."""

    def samples(self) -> SampleSet | None:
        """Native measurements, or None for a source that has none (analytic models)."""
        return None

    def info(self) -> dict:
        """Metadata as a JSON-serialisable dict."""
        s = self.samples() if self.measured else None
        d = {
            "name": self.name,
            "kind": type(self).__name__,
            "isotropic": bool(self.isotropic),
            "reciprocal": bool(self.reciprocal),
            "measured": bool(self.measured),
        }
        if s is not None:
            d["samples"] = len(s)
            d.update(s.invalid_counts())
        return d

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}>"


def is_scattered(source) -> bool:
    """True for measured sources with few, scattered measurements (fewer than
    :data:`SCATTERED_MAX`: fitted and validated on them); False for analytic sources and
    for sources whose ``eval`` stands for a dense measurement (``sample_fit`` False, RGL)."""
    if not getattr(source, "measured", False) or not getattr(source, "sample_fit", True):
        return False
    ss = source.samples()
    return ss is not None and len(ss) < SCATTERED_MAX


def eval_chunked(source, wi: np.ndarray, wo: np.ndarray, progress: bool = False,
                 desc: str = "evaluating source") -> np.ndarray:
    """``source.eval(wi, wo)`` in chunks of :data:`EVAL_CHUNK` pairs (bounded memory), with
    a progress bar over more than 100,000 pairs when *progress*; returns ``(N, 3)``."""
    n = wi.shape[0]
    out = np.empty((n, 3))
    with progress_bar(progress and n > 100_000, n, desc) as bar:
        for s in range(0, n, EVAL_CHUNK):
            out[s:s + EVAL_CHUNK] = source.eval(wi[s:s + EVAL_CHUNK], wo[s:s + EVAL_CHUNK], check=False)
            bar.update(min(EVAL_CHUNK, n - s))
    return out


def require_source(obj, where: str = "this function") -> "BRDFSource":
    """*obj* itself if it is a :class:`BRDFSource`; otherwise an :class:`InputError`
    saying to resolve specs at the edge (with :func:`brdfactor.open_source`)."""
    if isinstance(obj, BRDFSource):
        return obj
    raise InputError(f"{where} needs a BRDFSource, got {type(obj).__name__} {obj!r}; "
                     "open a spec with brdfactor.open_source(spec)")
