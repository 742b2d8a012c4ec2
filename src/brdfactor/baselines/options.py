"""The options of the separable baseline fits: one frozen dataclass, validated once.

:func:`~.kautz1999.fit_kautz_mccool`, :func:`~.lawrence2004.fit_lawrence` and
:func:`~.matrix.sample_matrix` share :class:`SeparableOptions` — the parameterisation,
hemisphere map and resolution of the sampled matrix, its weights, the number of terms
and the iterative solvers' settings. A fit takes one as its second argument, or the
same names as keywords (today's calls ``fit_lawrence(src, terms=2, solver="hals")``),
or both (keywords override the object's fields):

>>> opts = SeparableOptions(terms=2, param="viewhalf", resolution=16)
>>> opts.param.name, opts.resolution, opts.replace(cosine=True).cosine
('viewhalf', 16, True)
>>> SeparableOptions(invalid_pairs="drop")
Traceback (most recent call last):
...
brdfactor.errors.UnknownChoiceError: unknown invalid_pairs 'drop'; valid choices: fill, mask

Every bad value raises a :class:`~brdfactor.errors.BRDFactorError` naming the option.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, unknown_choice
from ..factor.maps import HemisphereMap, get_map
from .params import Parameterisation, get_param

#: ways to treat entries without a valid value (:func:`.matrix.sample_matrix`)
INVALID_PAIRS = ("fill", "mask")
#: solvers of the weighted NMF (:func:`.lawrence2004.nmf`)
NMF_SOLVERS = ("mu", "hals")

#: the options that define the sampled matrix (besides ``param``, ``map`` and ``resolution``)
WEIGHT_OPTIONS = ("cosine", "solid_angle", "relative", "invalid_pairs")
#: the options that define the sampled matrix
MATRIX_OPTIONS = ("param", "map", "resolution") + WEIGHT_OPTIONS


def _integer(name: str, value, minimum: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) \
            or not float(value).is_integer():
        raise InputError(f"{name} must be an integer, got {value!r}")
    if int(value) < minimum:
        raise InputError(f"{name} must be >= {minimum}, got {int(value)}")
    return int(value)


def _flag(name: str, value) -> bool:
    if isinstance(value, (bool, np.bool_)) or (isinstance(value, numbers.Integral) and value in (0, 1)):
        return bool(value)
    raise InputError(f"{name} must be True or False, got {value!r}")


@dataclass(frozen=True)
class SeparableOptions:
    """Options of a separable fit (module docstring); checked and normalised on creation.

    Attributes
    ----------
    terms : int
        K, the number of terms (>= 1; the normalized decomposition has one).
    param : str or Parameterisation
        (u, v) parameterisation (:data:`.params.PARAMS`), stored resolved.
    map : str or HemisphereMap
        Hemisphere map of all textures, stored resolved.
    resolution : int
        Side of every texture (>= 2).
    cosine, solid_angle, relative : bool
        Weights of the fit (:mod:`.matrix`).
    invalid_pairs : {"fill", "mask"}
        Entries without a valid value: a low-weight continuation of their row, or
        weight 0 (:func:`.matrix.sample_matrix`).
    solver : {"mu", "hals"}
        The NMF solver (:mod:`.lawrence2004`).
    iters, tol : int >= 0, float >= 0, or None
        Limits of the iterative solvers; None: the fit's own default (weighted ALS of
        :mod:`.kautz1999`: 500, 1e-12; NMF: 2000, 1e-10).
    seed : int, None, SeedSequence or numpy Generator
        Seeds the NMF's initial factors.
    """

    terms: int = 1
    param: str | Parameterisation = "wiwo"
    map: str | HemisphereMap = "parabolic"
    resolution: int = 32
    cosine: bool = False
    solid_angle: bool = False
    relative: bool = False
    invalid_pairs: str = "fill"
    solver: str = "mu"
    iters: int | None = None
    tol: float | None = None
    seed: object = 0

    def __post_init__(self):
        put = object.__setattr__
        put(self, "terms", _integer("terms", self.terms, 1))
        put(self, "param", get_param(self.param))
        put(self, "map", get_map(self.map))
        put(self, "resolution", _integer("resolution", self.resolution, 2))
        for name in ("cosine", "solid_angle", "relative"):
            put(self, name, _flag(name, getattr(self, name)))
        if self.invalid_pairs not in INVALID_PAIRS:
            raise unknown_choice("invalid_pairs", self.invalid_pairs, INVALID_PAIRS)
        if self.solver not in NMF_SOLVERS:
            raise unknown_choice("NMF solver", self.solver, NMF_SOLVERS)
        if self.iters is not None:
            put(self, "iters", _integer("iters", self.iters, 0))
        if self.tol is not None:
            self._check_tol()
        self._check_seed()

    def _check_tol(self):
        ok = isinstance(self.tol, numbers.Real) and not isinstance(self.tol, (bool, np.bool_))
        if not ok or not math.isfinite(self.tol) or self.tol < 0:
            raise InputError(f"tol must be a finite number >= 0, got {self.tol!r}")
        object.__setattr__(self, "tol", float(self.tol))

    def _check_seed(self):
        if isinstance(self.seed, np.random.Generator):
            return
        try:
            np.random.default_rng(self.seed)
        except (TypeError, ValueError):
            raise InputError(f"seed must be an integer, None or a numpy Generator, "
                             f"got {self.seed!r}") from None

    def replace(self, **changes) -> "SeparableOptions":
        """A copy with *changes* (validated; unknown names raise InputError)."""
        unknown = sorted(set(changes) - set(FIELDS))
        if unknown:
            raise InputError(f"unknown separable option(s) {', '.join(unknown)}; "
                             f"valid: {', '.join(FIELDS)}")
        return dataclasses.replace(self, **changes) if changes else self

    @classmethod
    def merge(cls, options, changes: dict, *, allowed=None, what: str = "separable fit"):
        """*options* (a SeparableOptions or None for the defaults) with the keyword
        *changes* of a call applied; *changes* outside *allowed* (names, default all
        fields) raise an InputError naming them and the valid ones."""
        if options is None:
            options = cls()
        elif not isinstance(options, cls):
            raise InputError(f"{what}: options must be a SeparableOptions, got {type(options).__name__}")
        allowed = FIELDS if allowed is None else tuple(allowed)
        unknown = sorted(set(changes) - set(allowed))
        if unknown:
            raise InputError(f"{what}: unknown option(s) {', '.join(unknown)}; "
                             f"valid: {', '.join(allowed)}")
        return options.replace(**changes)


#: the field names of :class:`SeparableOptions`
FIELDS = tuple(f.name for f in dataclasses.fields(SeparableOptions))

__all__ = ["SeparableOptions", "FIELDS", "MATRIX_OPTIONS", "WEIGHT_OPTIONS", "INVALID_PAIRS",
           "NMF_SOLVERS"]
