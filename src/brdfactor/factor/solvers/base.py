r"""The solver contract: :class:`Solver`, its :class:`SolveResult`, the registry :data:`SOLVERS`.

A solver minimises, per colour channel *ch*,

.. math:: \|C_{ch}^{1/2}(A x - b_{ch})\|^2 + \|R x\|^2

(:mod:`brdfactor.factor.system`: rows of bilinear tap weights; *R* the √λ-weighted
Laplacian and gauge rows of :mod:`brdfactor.factor.smoothness`). A solver module lists
``SOLVERS = (Solver(name, description, solve, progress_total),)``; it is then
registered by discovery (a new solver is one new module in this package). Its

``solve(problem, data, make_reg, *, tol, progress) -> (X, SolveResult)``

takes a :class:`~brdfactor.factor.system.Problem`, the fit's
:class:`~brdfactor.factor.system.Samples`, ``make_reg(problem)`` building the
:class:`~brdfactor.factor.smoothness.Regulariser` of a problem (so multiresolution
solvers can use coarser ones), the relative residual ``tol`` at which to stop and an
optional progress bar advanced up to ``progress_total(problem, data)``; *X* is the
``(n_unknowns, 3)`` solution (log texels then log α, one column per channel), and the
result's :attr:`SolveResult.observed` says which unknowns the data reach
(:func:`brdfactor.factor.system.observed_unknowns`, the one definition).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

from ..._json import to_jsonable
from ...base.registry import Registry


@dataclass
class SolveResult:
    """Diagnostics of one solve (three channels).

    Attributes
    ----------
    solver : str
    iterations : list of int
        Iterations per channel (for multiresolution solvers: at the finest level).
    residual : list of float
        Relative residual of the normal equations per channel,
        :math:`\\|(A^\\top C A + R^\\top R)x - A^\\top C b\\| / \\|A^\\top C b\\|`.
    converged : list of bool
    time_s : float
        Wall time of the solve (including building the system).
    info : dict
        Solver-specific details (factor precision, levels, fallbacks, ...).
    observed : (n_unknowns,) bool array or None
        Unknowns reached by some valid sample (not serialised).
    """

    solver: str
    iterations: list
    residual: list
    converged: list
    time_s: float
    info: dict = field(default_factory=dict)
    observed: np.ndarray | None = field(default=None, repr=False)

    @property
    def all_converged(self) -> bool:
        return bool(all(self.converged))

    def to_dict(self) -> dict:
        return {"solver": self.solver, "iterations": [int(i) for i in self.iterations],
                "residual": [float(r) for r in self.residual],
                "converged": [bool(c) for c in self.converged], "time_s": float(self.time_s),
                "info": to_jsonable(self.info)}


class SolveFunction(Protocol):
    """The signature every solver's ``solve`` has (the contract of the module docstring)."""

    def __call__(self, problem, data, make_reg, *, tol: float = 1e-10,
                 progress=None) -> tuple[np.ndarray, SolveResult]: ...


def _per_channel(problem, data) -> int:
    return 3


@dataclass(frozen=True)
class Solver:
    """A registered solver (see the module docstring).

    Attributes
    ----------
    name : str
    description : str
        One line for help texts.
    solve : SolveFunction
        ``(problem, data, make_reg, *, tol, progress) -> (X, SolveResult)``.
    progress_total : callable(problem, data) -> int
        Units of work that ``solve`` reports to its progress bar.
    takes_normal_equations : bool
        ``solve`` accepts ``ne=``, the data's accumulated normal equations
        (:class:`~brdfactor.factor.system.NormalEquations`), instead of a pass of its own.
    """

    name: str
    description: str
    solve: SolveFunction
    progress_total: Callable = _per_channel
    takes_normal_equations: bool = False


#: name -> :class:`Solver`, discovered from the modules of this package
SOLVERS = Registry("solver", discover=(__package__, "SOLVERS"))


def get_solver(name) -> Solver:
    """The solver *name* (``fast``, ``qmr``, ``lsmr``) or a :class:`Solver` itself."""
    if isinstance(name, Solver):
        return name
    return SOLVERS[name]
