"""Solvers of the factorization's least-squares problem: ``fast`` (streamed normal
equations, dense Cholesky shared by the channels), ``qmr`` (the 2001 paper's path:
QMR on the normal equations, averaging initial guess, coarse-to-fine) and ``lsmr``
(the stacked rectangular system, a check). Each is one module, registered by discovery
in :data:`SOLVERS` (the contract: :mod:`.base`)."""
from .base import SOLVERS, SolveResult, Solver, get_solver

__all__ = ["SOLVERS", "SolveResult", "Solver", "get_solver"]
