"""Solver interface: the :class:`SolveResult` diagnostics and the solver registry.

A solver module defines ``NAME`` and ``solve(problem, data, make_reg, *, tol, x0,
progress) -> (X, SolveResult)``: *data* is a :class:`~brdfactor.factor.system.Samples`,
*make_reg(problem)* builds the :class:`~brdfactor.factor.smoothness.Regulariser`
for a problem (so multiresolution solvers can use coarser ones), *X* is the
``(n_unknowns, 3)`` solution (log texels then log α, one column per channel).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field

import numpy as np

from ..._json import to_jsonable
from ...errors import unknown_choice

#: name -> module (within brdfactor.factor.solvers)
SOLVERS = {"fast": "fast", "qmr": "qmr", "lsmr": "lsmr"}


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
    """

    solver: str
    iterations: list
    residual: list
    converged: list
    time_s: float
    info: dict = field(default_factory=dict)

    @property
    def all_converged(self) -> bool:
        return bool(all(self.converged))

    def to_dict(self) -> dict:
        return {"solver": self.solver, "iterations": [int(i) for i in self.iterations],
                "residual": [float(r) for r in self.residual],
                "converged": [bool(c) for c in self.converged], "time_s": float(self.time_s),
                "info": to_jsonable(self.info)}


def get_solver(name: str):
    """The solver module *name* (``fast``, ``qmr``, ``lsmr``)."""
    if name not in SOLVERS:
        raise unknown_choice("solver", name, SOLVERS)
    return importlib.import_module(f"{__package__}.{SOLVERS[name]}")
