"""What a fit reports: :class:`FitReport`, the typed diagnostics of :func:`~brdfactor.factor.fit.fit`.

Like :class:`~brdfactor.factor.solvers.SolveResult` (and scipy ``lsmr``'s documented
outputs) it says what was solved and how well: the options as used, the data, the
solve, the errors and the times. A fitted :class:`~brdfactor.factor.model.FactoredBRDF`
carries it as ``fac.report``; ``fac.meta`` is :meth:`FitReport.to_meta`, the same keys
in the same order that ``.bfac`` files have always stored (brdfactor 0.2), and
:meth:`FitReport.from_meta` reads them back (``None`` for files not made by a fit).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

#: how λ is scaled (:mod:`brdfactor.factor.smoothness`), recorded in every report
LAM_SCALING = "lam * total data weight / texels"


@dataclass
class FitReport:
    """Diagnostics of one fit.

    Attributes
    ----------
    source : str
        Name of the fitted source.
    origin : {"measurements", "random pairs", "given"}
        Where the samples came from.
    layout : str
    maps : list of str
        Map spec per texture.
    resolutions : list of [H, W]
    lam : float
        λ used (chosen by CV when ``lam_requested`` is ``"auto"``).
    lam_requested : float or "auto"
    solver, weights, invalid, interpolation : str
        The options as used.
    weights_how : str
        How the weights were obtained ("data", "8-NN estimate", ...).
    seed, refine : int
    samples : int
        Samples gathered (before rotations); ``rows``: rows of the linear system.
    rows, rotation_copies : int
    invalid_counts : dict
        ``samples``, ``nan``, ``negative``, ``zero``, ``invalid_total``,
        ``invalid_per_channel`` (and ``floored``, ``floor`` with ``invalid="floor"``; ``dark`` with
        ``invalid="dark"``: the zeros fitted as dark).
    errors : dict
        ``fit`` (float and ``8bit`` metrics on the fit samples) and ``validation``
        (fresh pairs or held-out samples, with its ``kind``), see :mod:`.metrics`.
    times : dict
        ``samples_s``, ``lambda_s``, ``solve_s``, (``refine_s``), ``errors_s``, ``total_s``.
    solve : dict
        :meth:`SolveResult.to_dict` of the final solve.
    cv : dict or None
        The λ selection's cross-validation (``lams``, ``log_rmse``, ``best``, ...) and/or
        ``at_lam``: the K-fold errors at the λ used.
    lam_scaling : str
    pairs : {"uniform", "mixed"} or None
        How the random pairs were drawn (None: the samples were measurements or given).
    """

    source: str
    origin: str
    layout: str
    maps: list
    resolutions: list
    lam: float
    lam_requested: object
    solver: str
    weights: str
    weights_how: str
    invalid: str
    seed: int
    refine: int
    interpolation: str
    samples: int
    rows: int
    rotation_copies: int
    invalid_counts: dict
    errors: dict
    times: dict
    solve: dict
    cv: dict | None = None
    lam_scaling: str = LAM_SCALING
    pairs: str | None = None

    #: the order of the keys in ``meta`` (as brdfactor 0.2 wrote them)
    META_KEYS = ("source", "origin", "layout", "maps", "resolutions", "lam", "lam_requested", "lam_scaling",
                 "solver", "weights", "weights_how", "invalid", "seed", "refine", "interpolation", "samples",
                 "rows", "rotation_copies", "invalid_counts", "errors", "times", "solve", "cv", "pairs")

    def to_meta(self) -> dict:
        """The report as the model's ``meta`` dict (the keys of :attr:`META_KEYS`, in order)."""
        return {k: getattr(self, k) for k in self.META_KEYS}

    @classmethod
    def from_meta(cls, meta: dict) -> "FitReport | None":
        """The report stored in a model's ``meta``, or None when it was not made by a fit."""
        names = {f.name for f in dataclasses.fields(cls)}
        required = {f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING}
        if not isinstance(meta, dict) or not required <= set(meta):
            return None
        return cls(**{k: v for k, v in meta.items() if k in names})
