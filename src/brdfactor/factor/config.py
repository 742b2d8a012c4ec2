r"""The configuration of a fit: :class:`FitConfig`, one frozen, self-validating record.

Every option of :func:`brdfactor.factor.fit.fit` is a field here, with its default, its
help text and (for registry-backed options) its valid choices, so the ``brdfactor fit``
command line is built from these fields (:func:`cli_options`) and cannot go stale.

>>> cfg = FitConfig(layout="hd", lam=0.01)
>>> cfg.layout, cfg.resolution, cfg.model_interpolation
('hd', 32, 'log')
>>> cfg.replace(refine=2, interpolation="linear").refine
2
>>> FitConfig(weights="area")
Traceback (most recent call last):
...
brdfactor.errors.UnknownChoiceError: unknown weights 'area'; valid choices: cosine, solid-angle, uniform
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..errors import FitError, InputError, unknown_choice
from .layout import Layout
from .layouts import LAYOUTS, get_layout
from .maps import MAPS, HemisphereMap, get_map
from .memory import parse_bytes
from .model import INTERPOLATIONS
from .solvers import SOLVERS, Solver

#: random pairs drawn for analytic sources when ``samples`` is None
DEFAULT_SAMPLES = 200_000
#: distributions of the random pairs (:func:`brdfactor.factor.data.gather`)
PAIRS = ("uniform", "mixed")
#: per-sample weights (:mod:`brdfactor.factor.data`)
WEIGHTS = ("uniform", "solid-angle", "cosine")
#: treatment of zero, negative and NaN values (:mod:`brdfactor.factor.data`)
INVALID = ("mask", "dark", "floor")
#: largest texture side a fit accepts (a 1024² map is 1M unknowns: far beyond a dense solve,
#: and 30× the resolution of the 2001 paper's maps)
MAX_RESOLUTION = 1024


def _opt(help_text: str, *, metavar: str | None = None, choices=None, parse=str, cli: bool = True,
         flag: bool = False) -> dict:
    """Field metadata: the help text, metavar, choices (a callable: registries load
    lazily) and text parser of the field's command-line option; ``cli=False`` keeps it
    off the command line; ``flag=True`` makes it a switch without a value."""
    return {"help": help_text, "metavar": metavar, "choices": choices, "parse": parse, "cli": cli, "flag": flag}


def parse_flag(text) -> bool:
    """A switch given on the command line -> True."""
    return True


def parse_resolution(text: str):
    """``"32"`` -> 32, ``"16,32"`` -> [16, 32] (one per texture)."""
    try:
        vals = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"--resolution must be integers, got {text!r}") from None
    if not vals or any(v < 2 for v in vals):
        raise InputError(f"--resolution must be >= 2, got {text!r}")
    return vals[0] if len(vals) == 1 else vals


def parse_maps(text: str):
    """``"parabolic"`` -> "parabolic"; ``"polar,polar_sqrt,polar"`` -> one map per texture. A
    ``key=value`` item continues the map spec before it (``"parabolic:shrink=1,polar"``)."""
    items = []
    for part in str(text).split(","):
        part = part.strip()
        if items and "=" in part and ":" not in part:
            items[-1] += "," + part
        elif part:
            items.append(part)
    if not items:
        raise InputError(f"--map needs a map name, got {text!r}")
    return items[0] if len(items) == 1 else items


def parse_lam(text: str):
    """``"0.1"`` -> 0.1, ``"auto"`` -> "auto"."""
    if text == "auto":
        return "auto"
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"--lam must be a number or 'auto', got {text!r}") from None
    if not v >= 0:
        raise InputError(f"--lam must be >= 0, got {text!r}")
    return v


def parse_memory(text: str) -> int:
    """``"8G"``, ``"512M"`` -> bytes (:func:`brdfactor.factor.memory.parse_bytes`)."""
    return parse_bytes(text)


def parse_int(text: str) -> int:
    """An integer option's text -> int (InputError otherwise)."""
    try:
        return int(text)
    except ValueError:
        raise InputError(f"expected an integer, got {text!r}") from None


def _sizes(resolution) -> list:
    """``32``, ``(16, 32)`` or a list of them -> list of entries (validated later per texture)."""
    return list(resolution) if isinstance(resolution, list) else [resolution]


def _integral(x) -> bool:
    """True for an integer (or an integer-valued number), not a bool."""
    try:
        return not isinstance(x, (bool, str)) and float(x) == int(x)
    except (TypeError, ValueError, OverflowError):
        return False


def _check_size(r) -> None:
    hw = (r, r) if np.isscalar(r) else tuple(r)
    if len(hw) != 2 or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in hw):
        raise InputError(f"resolution must be an integer or (H, W) integers, got {r!r}")
    if not all(1 <= int(v) <= MAX_RESOLUTION for v in hw):
        raise InputError(f"resolution must be within 1..{MAX_RESOLUTION}, got {r!r}")


@dataclass(frozen=True)
class FitConfig:
    """All options of a homomorphic fit (see :func:`brdfactor.factor.fit.fit` for the maths).

    Attributes
    ----------
    layout : str or Layout
        Factor layout (:data:`brdfactor.factor.layouts.LAYOUTS`), or a sum ``"A+B"``.
    map : str, HemisphereMap, or a tuple/list of them (one per texture)
        Hemisphere map (:data:`brdfactor.factor.maps.MAPS`; ``NAME:shrink=S``).
    resolution : int, (H, W), or a list of them (one per texture)
    lam : float >= 0 or "auto"
        Dimensionless smoothness weight λ; ``"auto"``: K-fold CV over ``lam_grid``.
    solver : str
        :data:`brdfactor.factor.solvers.SOLVERS`.
    samples : int or None
        Random pairs for analytic/dense sources (None: the measurements, or
        :data:`DEFAULT_SAMPLES` pairs).
    pairs : {"uniform", "mixed"} or None
        Distribution of those random pairs: uniform in solid angle (the paper), or a
        share of them about the specular direction
        (:func:`brdfactor.directions.sampling.sample_mixed_pairs`); None: uniform, and
        mixed in :func:`brdfactor.factor.auto.auto_fit`.
    weights : {"uniform", "solid-angle", "cosine"}
    cv : int >= 2, or None (0 too)
        Report K-fold cross-validated errors (and K of ``lam="auto"``; default 5).
    seed : int >= 0
        Seeds sampling, rotations and folds: the same seed gives the same bytes.
    invalid : {"mask", "dark", "floor"}
        Zero, negative and NaN values (:mod:`brdfactor.factor.data`): all masked (the
        default); masked except zeros beside a positive channel inside a dark region, fitted
        as dark (``"dark"``); or all floored.
    validation : int >= 0
        Fresh random pairs for the validation errors (0: none).
    rotate : bool
        Rotational augmentation of isotropic measured data.
    tol : float > 0
        Relative residual at which the solvers stop.
    lam_grid : tuple of float or None
        λ candidates of ``lam="auto"`` (None: :data:`brdfactor.factor.cv.LAM_GRID`).
    refine : int >= 0
        Gauss–Newton steps on the linear-interpolation product (needs ``"linear"``).
    max_memory : int or None
        Bytes the fit may use (None: 3/4 of the memory available); see :mod:`.memory`.
    interpolation : {None, "log", "linear"}
        Lookup interpolation of the model; None: ``"linear"`` with ``refine``, else ``"log"``.
    kd : bool
        Fit an additive diffuse term, kd + α·∏ T (:mod:`.sumfit`).
    steps : int >= 1
        Levenberg–Marquardt steps of a fit with kd or a sum layout (``"pqpd+pqpd"``).
    isotropic_approx : bool
        Allow polar (1-D) maps on an anisotropic source: an isotropic approximation, asked for.
    """

    layout: str | Layout = field(default="pqp", metadata=_opt(
        "factor layout, or a sum of up to 3 of them such as pqpd+pqpd", metavar="LAYOUT[+LAYOUT...]",
        choices=lambda: LAYOUTS.choices))
    map: str | HemisphereMap | tuple = field(default="parabolic", metadata=_opt(
        "hemisphere map, NAME or NAME:shrink=S, or one per texture separated by commas", metavar="MAP[,MAP2...]",
        choices=lambda: MAPS.choices, parse=parse_maps))
    resolution: int | tuple | list = field(default=32, metadata=_opt(
        "texture size (square), or one per texture separated by commas", metavar="R[,R2...]",
        parse=parse_resolution))
    lam: float | str = field(default=0.1, metadata=_opt(
        "dimensionless smoothness weight, or 'auto' for selection by cross-validation", metavar="LAM|auto",
        parse=parse_lam))
    solver: str = field(default="fast", metadata=_opt("least-squares solver", choices=lambda: SOLVERS.choices))
    samples: int | None = field(default=None, metadata=_opt(
        f"fit N random direction pairs evaluated from the source (default: the measurements, or "
        f"{DEFAULT_SAMPLES} pairs for analytic sources)", metavar="N", parse=parse_int))
    pairs: str | None = field(default=None, metadata=_opt(
        "distribution of the random pairs of an unmeasured source: uniform in solid angle, or mixed (15 %% "
        "of them about the specular direction, where sharp highlights are; default: mixed with --auto, "
        "uniform otherwise)", choices=lambda: PAIRS))
    weights: str = field(default="uniform", metadata=_opt("per-sample weights", choices=lambda: WEIGHTS))
    cv: int | None = field(default=None, metadata=_opt("report K-fold cross-validation errors", metavar="K",
                                                                    parse=parse_int))
    seed: int = field(default=0, metadata=_opt("random seed (same seed, same output)", parse=parse_int))
    invalid: str = field(default="mask", metadata=_opt(
        "zero, negative and NaN values: all masked (mask, the default); masked except zeros beside a "
        "positive channel in a dark region, fitted as dark (dark: RGL's clipped colour channels); all "
        "floored (floor)", choices=lambda: INVALID))
    validation: int = field(default=100_000, metadata=_opt(
        "fresh random pairs for the validation error (0: none)", metavar="N", parse=parse_int))
    rotate: bool = field(default=True, metadata=_opt("rotational augmentation of isotropic data", cli=False))
    tol: float = field(default=1e-10, metadata=_opt("relative residual of the solve", cli=False))
    lam_grid: tuple | None = field(default=None, metadata=_opt("λ candidates of lam='auto'", cli=False))
    refine: int = field(default=0, metadata=_opt(
        "with --interpolation linear: Gauss-Newton steps fitting the product of linear lookups instead "
        "of the log-linear surrogate (2 is usually enough)", metavar="K", parse=parse_int))
    max_memory: int | None = field(default=None, metadata=_opt(
        "most memory the fit may use, e.g. 8G or 512M (default: 3/4 of the memory available); a dense "
        "solve that would exceed it falls back to the iterative qmr solver, or the fit is refused",
        metavar="BYTES", parse=parse_memory))
    interpolation: str | None = field(default=None, metadata=_opt(
        "lookup interpolation of the model: log (default; geometric, exactly the model the linear system "
        "solves, stored as log8 textures) or linear (the 2001 paper's filtering of texel values, stored as "
        "unorm8; the default with --refine)", choices=lambda: INTERPOLATIONS))
    kd: bool = field(default=False, metadata=_opt(
        "fit an additive diffuse term: f ~ kd + alpha * prod (Levenberg-Marquardt in log space; never worse "
        "on the fit samples than the product alone)", parse=parse_flag, flag=True))
    steps: int = field(default=15, metadata=_opt(
        "Levenberg-Marquardt steps of a fit with --kd or a sum layout such as pqpd+pqpd", metavar="N",
        parse=parse_int))
    isotropic_approx: bool = field(default=False, metadata=_opt(
        "allow polar (1-D) maps on an anisotropic source: fit an isotropic approximation of it",
        parse=parse_flag, flag=True))

    def __post_init__(self):
        self._check_choices()
        self._check_numbers()
        if self.refine and (self.kd or get_layout(self.layout).n_terms > 1):
            raise FitError("refine is for a single product without kd; a fit with kd or a sum of products "
                           "is already refined jointly (steps)")
        if self.refine and self.interpolation == "log":
            raise FitError("refine fits the linear-interpolation product; with interpolation='log' the "
                           "least-squares solution is already exact (use refine=0, or interpolation='linear')")
        for r in _sizes(self.resolution):
            _check_size(r)
        for m in self.map if isinstance(self.map, (list, tuple)) else [self.map]:
            get_map(m)
        self._check_per_texture()

    def _check_per_texture(self) -> None:
        """Lists of resolutions or maps give one entry per texture of the layout."""
        layout = get_layout(self.layout)
        names = ", ".join(layout.texture_names)
        for what, value in (("resolution", self.resolution), ("map", self.map)):
            if isinstance(value, list) or (what == "map" and isinstance(value, tuple)):
                if len(value) != layout.n_textures:
                    raise InputError(f"{what} gives {len(value)} entries but layout {layout.name} has "
                                     f"{layout.n_textures} textures ({names}): give one, or one per texture")

    def _check_choices(self) -> None:
        if not isinstance(self.layout, Layout):
            get_layout(self.layout)  # raises, listing the layouts (sums: "pqpd+pqpd")
        if not isinstance(self.solver, Solver) and self.solver not in SOLVERS:
            SOLVERS[self.solver]
        for name, value, valid in (("weights", self.weights, WEIGHTS), ("invalid", self.invalid, INVALID),
                                   ("pairs", self.pairs or "uniform", PAIRS)):
            if value not in valid:
                raise unknown_choice(name, value, valid)
        if self.interpolation is not None and self.interpolation not in INTERPOLATIONS:
            raise unknown_choice("interpolation", self.interpolation, INTERPOLATIONS)

    def _check_numbers(self) -> None:
        if not (self.lam == "auto" or (np.isscalar(self.lam) and not isinstance(self.lam, str)
                                       and float(self.lam) >= 0)):
            raise InputError(f"lam must be a number >= 0 or 'auto', got {self.lam!r}")
        for name, low in (("seed", 0), ("validation", 0), ("refine", 0), ("steps", 1)):
            value = getattr(self, name)
            if not _integral(value) or value < low:
                raise InputError(f"{name} must be an integer >= {low}, got {value!r}")
        if self.samples is not None and not (_integral(self.samples) and self.samples > 0):
            raise FitError(f"samples must be a positive count, got {self.samples}")
        if self.cv and not (_integral(self.cv) and self.cv >= 2):
            raise FitError(f"cross-validation needs K >= 2 folds, got {self.cv}")
        if not (np.isscalar(self.tol) and float(self.tol) > 0):
            raise InputError(f"tol must be a number > 0, got {self.tol!r}")
        if self.max_memory is not None and not (_integral(self.max_memory) and self.max_memory > 0):
            raise InputError(f"max_memory must be a positive number of bytes, got {self.max_memory!r}")
        if self.lam_grid is not None and not (len(self.lam_grid) and all(float(v) >= 0 for v in self.lam_grid)):
            raise InputError(f"lam_grid must be a non-empty list of numbers >= 0, got {self.lam_grid!r}")

    @property
    def model_interpolation(self) -> str:
        """The model's interpolation: as given, else ``"linear"`` with ``refine``, else ``"log"``."""
        if self.interpolation is not None:
            return self.interpolation
        return "linear" if self.refine else "log"

    def replace(self, **changes) -> "FitConfig":
        """A copy with *changes* (validated again)."""
        return dataclasses.replace(self, **changes)


def cli_options() -> list:
    """The fields of :class:`FitConfig` that ``brdfactor fit`` exposes, as
    ``(field, metadata)`` pairs (order of the dataclass)."""
    return [(f, f.metadata) for f in dataclasses.fields(FitConfig) if f.metadata.get("cli")]
