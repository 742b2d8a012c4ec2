r"""Neural-BRDF weights (Sztrajman et al. 2021).

A. Sztrajman, G. Rainer, T. Ritschel, T. Weyrich, "Neural BRDF Representation and
Importance Sampling", Computer Graphics Forum 40(6), 2021; code and weights at
github.com/asztr/Neural-BRDF.

Each file is the Keras 2.2.4 HDF5 weight file of one small network fitted to one
MERL material:

.. math::
   x = (\sin\theta_h,\ 0,\ \cos\theta_h,\ d_x,\ d_y,\ d_z), \quad
   y_1 = \mathrm{ReLU}(x W_1 + b_1), \quad y_2 = \mathrm{ReLU}(y_1 W_2 + b_2), \quad
   f = \max\big(e^{\,y_2 W_3 + b_3} - 1,\ 0\big)

with ``W1 (6, 21)``, ``W2 (21, 21)``, ``W3 (21, 3)`` (datasets
``dense_k/dense_k/kernel:0`` and ``bias:0``). ``f`` is RGB in MERL units with the
MERL channel scales (1/1500, 1.15/1500, 1.66/1500) already applied, i.e. sr⁻¹.

Input convention, checked against the authors' code
---------------------------------------------------
* The half vector enters with :math:`\phi_h = 0` (``coords.rangles_to_rvectors``;
  ``nbrdf_npy.cpp`` sets ``phi_h = 0``).
* The difference vector is that of the **light** direction:
  :math:`d = R_y(-\theta_h) R_z(-\phi_h)\,\omega_i` (``nbrdf_npy.cpp`` calls the
  dj_brdf ``io_to_hd(i, o)`` with ``i`` = Mitsuba's ``bRec.wo``, the direction
  toward the light; dj_brdf's ``i`` is "toward the light source", and the
  training loss weights by :math:`\cos\theta_i` computed from this same ``d``).
  That is :func:`brdfactor.directions.difference_vector` (``wi``, ``wo``).
* The authors' evaluators clamp the output at 0: ``max(exp(x) - 1, 0)`` in
  ``nn.h`` and ``relu(exp(x) - 1)`` in the PyTorch code. Done here too.
* :math:`\phi_d` is **not** folded by the authors: training draws
  :math:`\phi_d \in [0, 2\pi)` and the Mitsuba plugin passes ``d`` as is. The raw
  network is therefore only approximately reciprocal: swapping ωi and ωo maps
  :math:`\phi_d \to \phi_d + \pi`, and the 50 fits change by a few per cent
  (median |Δ log f| ≈ 0.03–0.07 where it matters) under that swap.

Modes (``phi_d=``):

``"symmetric"`` (default)
    :math:`f = \tfrac12\,[N(d) + N(\bar d)]`, :math:`\bar d = (-d_x, -d_y, d_z)`:
    the network averaged over the two MERL-equivalent configurations
    (MERL stores φd ∈ [0, π) and relies on reciprocity for the rest). Exactly
    reciprocal, continuous; within the fit's own asymmetry of the original.
``"fold"``
    φd folded into [0, π) as MERL's lookup does (``d → d̄`` when ``d_y < 0``, and
    ``d_x >= 0`` chosen on the in-plane line ``d_y = 0``): reciprocal, but
    discontinuous across the in-plane configurations by the fit's asymmetry.
``"raw"``
    Exactly the authors' evaluation (``nn.h``). Not reciprocal (flag False).

All modes are exactly isotropic (the input depends on θh, θd, φd only).
Evaluation is vectorised float64 in chunks shared out between the cores: the 1,458,000
pairs of the MERL grid take about 0.55 s in the default mode on a shared 2-core machine
(0.8–1.1 s on one core).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .._optional import require
from .._threads import blas_threads, map_rows
from ..base.source import BRDFSource
from ..errors import FileFormatError, InputError, unknown_choice
from ..registry import Format, FormatOption

HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
#: (dataset path, shape) of every weight, in network order
LAYERS = (
    ("dense_1/dense_1/kernel:0", (6, 21)), ("dense_1/dense_1/bias:0", (21,)),
    ("dense_2/dense_2/kernel:0", (21, 21)), ("dense_2/dense_2/bias:0", (21,)),
    ("dense_3/dense_3/kernel:0", (21, 3)), ("dense_3/dense_3/bias:0", (3,)),
)
MODES = ("symmetric", "fold", "raw")
_CHUNK = 1 << 16


def read_weights(path) -> list:
    """Read and validate the six weight arrays of a Neural-BRDF ``.h5`` file.

    Returns
    -------
    list of 6 float64 arrays
        ``[W1 (6,21), b1 (21,), W2 (21,21), b2 (21,), W3 (21,3), b3 (3,)]``.

    Raises
    ------
    FileFormatError
        Not HDF5, a dataset missing, a wrong shape, or a non-finite weight.
    """
    h5py = require("h5py", "reading Neural-BRDF .h5 files")
    path = Path(path)
    try:
        fh = h5py.File(path, "r")
    except (OSError, ValueError) as exc:
        raise FileFormatError(path, f"not a readable HDF5 file ({exc})") from None
    out = []
    with fh:
        for name, shape in LAYERS:
            if name not in fh:
                raise FileFormatError(path, f"Neural-BRDF dataset {name!r} is missing")
            ds = fh[name]
            if not isinstance(ds, h5py.Dataset):
                raise FileFormatError(path, f"{name!r} is not a dataset")
            if ds.shape != shape:
                raise FileFormatError(path, f"dataset {name!r} has shape {ds.shape}, expected {shape}")
            try:
                a = np.asarray(ds[()], dtype=np.float64)
            except (TypeError, ValueError, OSError) as exc:
                raise FileFormatError(path, f"dataset {name!r} is not numeric ({exc})") from None
            if not np.all(np.isfinite(a)):
                raise FileFormatError(path, f"dataset {name!r} has {int((~np.isfinite(a)).sum())} "
                                            "non-finite weights")
            out.append(a)
    return out


def network_input(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    r"""The network input ``(N, 6)`` = (sin θh, 0, cos θh, d) for direction pairs.

    Trig-free: with :math:`r = \sqrt{h_x^2 + h_y^2} = \sin\theta_h`,
    :math:`(\cos\phi_h, \sin\phi_h) = (h_x, h_y)/r` (``(1, 0)`` at r = 0, as
    ``arctan2(0, 0) = 0``), :math:`u + iv = e^{-i\phi_h}(\omega_{i,x} + i\omega_{i,y})`
    and :math:`d = (h_z u - r\,\omega_{i,z},\ v,\ r u + h_z \omega_{i,z})`.
    """
    s = wi + wo
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    hx, hy, hz = s[:, 0], s[:, 1], s[:, 2]
    r = np.hypot(hx, hy)
    safe = r > 0
    rr = np.where(safe, r, 1.0)
    c = np.where(safe, hx / rr, 1.0)
    sn = np.where(safe, hy / rr, 0.0)
    u = c * wi[:, 0] + sn * wi[:, 1]
    v = -sn * wi[:, 0] + c * wi[:, 1]
    x = np.empty((wi.shape[0], 6))
    x[:, 0] = r
    x[:, 1] = 0.0
    x[:, 2] = hz
    x[:, 3] = hz * u - r * wi[:, 2]
    x[:, 4] = v
    x[:, 5] = r * u + hz * wi[:, 2]
    return x


def forward(weights, x: np.ndarray) -> np.ndarray:
    """The network on inputs ``x (N, 6)`` -> ``(N, 3)``, ``max(exp(.) - 1, 0)``, in chunks."""
    w1, b1, w2, b2, w3, b3 = weights
    out = np.empty((x.shape[0], 3))
    for s in range(0, x.shape[0], _CHUNK):
        y = x[s:s + _CHUNK] @ w1
        y += b1
        np.maximum(y, 0.0, out=y)
        y = y @ w2
        y += b2
        np.maximum(y, 0.0, out=y)
        y = y @ w3
        y += b3
        np.maximum(np.expm1(y), 0.0, out=out[s:s + _CHUNK])
    return out


class NeuralBRDF(BRDFSource):
    """A Neural-BRDF network (Sztrajman et al. 2021) as a BRDF source.

    Parameters
    ----------
    weights : list of 6 arrays
        As returned by :func:`read_weights`.
    name : str
    phi_d : {"symmetric", "fold", "raw"}
        How φd enters (see the module docstring); ``"raw"`` is the authors' exact
        evaluation, the others are reciprocal.
    """

    isotropic = True
    measured = False

    def __init__(self, weights, name: str = "nbrdf", phi_d: str = "symmetric", path=None):
        if phi_d not in MODES:
            raise unknown_choice("phi_d mode", phi_d, MODES)
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        for w, (nm, shape) in zip(self.weights, LAYERS):
            if w.shape != shape:
                raise InputError(f"weight {nm} must have shape {shape}, got {w.shape}")
        self.name = name
        self.phi_d = phi_d
        self.path = None if path is None else str(path)
        self.reciprocal = phi_d != "raw"

    @classmethod
    def from_file(cls, path, phi_d: str = "symmetric") -> "NeuralBRDF":
        """Open a Neural-BRDF ``.h5`` file (validated whole)."""
        path = Path(path)
        return cls(read_weights(path), name=f"nbrdf {path.stem}", phi_d=phi_d, path=path)

    def eval_input(self, x: np.ndarray) -> np.ndarray:
        """Evaluate at network inputs ``x (N, 6)`` with this source's φd mode."""
        x = np.asarray(x, dtype=np.float64)
        if self.phi_d == "raw":
            return forward(self.weights, x)
        xb = x.copy()
        xb[:, 3:5] *= -1.0
        if self.phi_d == "symmetric":
            out = forward(self.weights, x)
            out += forward(self.weights, xb)
            out *= 0.5
            return out
        # fold: phi_d in [0, pi): d_y > 0, or d_y == 0 and d_x >= 0
        flip = (x[:, 4] < 0) | ((x[:, 4] == 0) & (x[:, 3] < 0))
        x = np.where(flip[:, None], xb, x)
        return forward(self.weights, x)

    def _eval(self, wi, wo):
        # the matmuls are narrow (N×6 @ 6×21): memory-bound, and multi-threaded
        # OpenBLAS busy-waits on a loaded machine (measured 3.6 s vs 0.67 s here); so one
        # BLAS thread, and chunks of pairs shared out between Python threads instead
        out = np.empty((wi.shape[0], 3))
        with blas_threads(1):
            map_rows(lambda s, e: self.eval_input(network_input(wi[s:e], wo[s:e])), wi.shape[0], _CHUNK, out)
        return out

    def info(self) -> dict:
        d = super().info()
        d.update({"phi_d": self.phi_d, "file": self.path, "network": "6-21-21-3 ReLU, exp(x)-1",
                  "reference": FORMATS[0].reference})
        return d


def _sniff(path: Path, head: bytes) -> bool:
    if not head.startswith(HDF5_MAGIC):
        return False
    try:
        import h5py
    except ImportError:  # cannot confirm; claim by extension only
        return path.suffix.lower() in (".h5", ".hdf5")
    try:
        with h5py.File(path, "r") as fh:
            return "dense_1/dense_1/kernel:0" in fh and "dense_3/dense_3/bias:0" in fh
    except Exception:
        return False


def _open(path: Path, member, phi_d: str = "symmetric"):
    return NeuralBRDF.from_file(path, phi_d=phi_d)


FORMATS = [Format(
    name="nbrdf",
    description="Neural-BRDF Keras HDF5 weights (6-21-21-3 network fitted to a MERL material)",
    extensions=(".h5",),
    sniff=_sniff,
    open=_open,
    priority=10,
    options={"phi_d": FormatOption(MODES, "symmetric",
                                   "how phi_d enters the network: symmetric (averaged over the two "
                                   "MERL-equivalent configurations, reciprocal), fold (folded into "
                                   "[0, pi) as MERL's lookup), raw (the authors' exact evaluation, "
                                   "not reciprocal)")},
    magic=(HDF5_MAGIC,),
    reference="Sztrajman, Rainer, Ritschel & Weyrich, Neural BRDF Representation and "
              "Importance Sampling, CGF 2021",
)]
