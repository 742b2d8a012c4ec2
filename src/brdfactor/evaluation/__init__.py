"""Evaluation: the compared methods at equal storage, their errors, batch runs and tables.

* :mod:`.methods`  — ``paper``, ``best`` and the separable baselines (``get_method``);
* :mod:`.evaluate` — ``evaluate(source, approx)``, ``cross_validated_evaluate``,
  ``fit_and_evaluate``;
* :mod:`.batch`    — every (material, method) task of whole databases on Dask;
* :mod:`.tables`   — summary tables (median and quartiles per dataset and method).
"""
from .evaluate import cross_validated_evaluate, evaluate, fit_and_evaluate
from .methods import COMPARISON_METHODS, METHODS, TEXEL_BUDGET, Method, get_method, parse_methods

__all__ = ["evaluate", "cross_validated_evaluate", "fit_and_evaluate", "Method", "METHODS",
           "COMPARISON_METHODS", "TEXEL_BUDGET", "get_method", "parse_methods"]
