r"""The methods compared by the evaluation, all at **equal storage**.

The comparison point is the storage of the 2001 paper's ``pqp`` model at 32×32:
two textures, :data:`TEXEL_BUDGET` = 2 × 32 × 32 = 2048 texels per colour channel
(6 KiB at 8 bits per channel). Every method here is fitted within that budget:

=============  =====================================================================
``paper``      homomorphic factorization as in McCool, Ang & Ahmad 2001:
               :math:`\alpha\,p(\omega_i)\,q(h)\,p(\omega_o)`, 32×32 parabolic maps,
               uniform weights, the paper's QMR solver and a **fixed** λ =
               :data:`PAPER_LAM`. The paper does not state its λ (nor its scaling);
               0.1 is brdfactor's documented default of the dimensionless λ
               (:mod:`brdfactor.factor.smoothness`), not a value from the paper.
``paper-fast`` ``paper`` with the direct (Cholesky) solver: the same system, the same
               solution to the solvers' tolerance, much faster (used for batches).
``best``       this project's best settings at the same 2048 texels
               (:data:`BEST_OPTIONS`, :data:`BEST_SCATTERED`; the study that chose
               them: :data:`BEST_EVIDENCE`).
``svd1``       Kautz & McCool 1999: first SVD term, :math:`g(\omega_i)h(\omega_o)`,
               two 32×32 textures.
``svd-hd``     the same in their Gram–Schmidt half/difference frame, :math:`g(h)h(d)`.
``svd-k``      :data:`SVD_TERMS` signed SVD terms at equal storage (16×16 textures).
``normalized`` Kautz & McCool's normalized decomposition (one positive term, 32×32).
``nmf``        Lawrence, Rusinkiewicz & Ramamoorthi 2004: :data:`NMF_TERMS`-term
               non-negative factorization at equal storage (16×16 textures).
=============  =====================================================================

Each :class:`Method` has ``fit(source, seed=0) -> BRDFSource``; the model has
``texel_count`` and ``storage_bytes(bits)`` and its ``meta["fit_time_s"]``,
``meta["method"]``. Separable models store one float32 RGB scale per texture more
than a factored one (12 bytes each), within 0.3 % of the budget.

>>> from brdfactor.evaluation.methods import get_method
>>> model = get_method("paper").fit("ggx-aniso", seed=0)          # doctest: +SKIP
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from ..errors import unknown_choice

#: texels per colour channel of every method (2 textures of 32×32)
TEXEL_BUDGET = 2 * 32 * 32
#: fresh pairs of the held-out score that chooses among ``select`` variants
SELECT_PAIRS = 20_000
#: the fixed λ of ``paper`` (the paper's own value is not given; see module doc)
PAPER_LAM = 0.1
#: signed SVD terms of ``svd-k`` and NMF terms of ``nmf`` (16×16 textures each)
SVD_TERMS = 4
NMF_TERMS = 4

PAPER_OPTIONS = {"layout": "pqp", "map": "parabolic", "resolution": 32, "lam": PAPER_LAM,
                 "solver": "qmr", "weights": "uniform", "interpolation": "linear"}

#: Settings of ``best`` for analytic and dense measured sources: λ fixed, 2 Gauss–Newton
#: steps on the rendered product (``refine=2``), and the layout/map chosen per material
#: among three variants by the fit's own held-out error (fresh pairs independent of the
#: evaluation's; criterion: float rel RMS, the paper's objective). See :data:`BEST_EVIDENCE`.
BEST_OPTIONS = {"layout": "pqp", "map": "parabolic", "resolution": 32, "lam": PAPER_LAM,
                "solver": "fast", "weights": "uniform", "refine": 2,
                "select": [{"layout": "pqp", "map": "parabolic"}, {"layout": "pqp", "map": "concentric"},
                           {"layout": "hd", "map": "parabolic"}]}
#: λ grid of ``best`` on scattered data. ``factor.cv.LAM_GRID`` (1e-4 .. 10) is too low for
#: CURET: on samples 1, 5, 12, 30, 45, 61 the CV error still falls at its top (10); on this
#: grid samples 1, 5, 61 choose 30, 10, 100 (interior minima).
SCATTERED_LAM_GRID = (3.0, 10.0, 30.0, 100.0, 300.0)
#: Overrides of ``best`` for scattered measured sources (CURET): λ by 3-fold CV over
#: :data:`SCATTERED_LAM_GRID` on the training data only (nested inside the evaluation's
#: K-fold CV), no layout selection (one CV per variant would triple the cost), parabolic pqp.
BEST_SCATTERED = {"lam": "auto", "lam_grid": SCATTERED_LAM_GRID, "cv": 3, "select": None}
#: The study behind the choices (``evaluation/tests/study_best.py``, 50 000 fit pairs,
#: 20 000 validation pairs, 64² sphere rendered with the 8-bit model; CURET 5-fold held
#: out). Float validation rel RMS and sphere PSNR (dB), paper settings -> candidate:
BEST_EVIDENCE = """\
refine=2 (GN on the product): ggx-aniso 0.321 -> 0.174, PSNR 25.2 -> 27.7; gold-paint 0.131 -> 0.120,
  37.0 -> 38.9; blue-fabric 0.183 -> 0.180, 43.0 -> 43.1 (better on every dense source);
  CURET 5 with lam 0.1: 0.367 -> 0.340 float but 8-bit log RMSE 0.33 -> 1.96 (worse).
concentric map (+refine=2): ggx-aniso 0.095, PSNR 33.5; gold-paint 0.120, 39.3; blue-fabric 0.182, 42.9.
hd layout: blue-fabric 0.132, PSNR 47.4 (much better); gold-paint 0.113, 37.3; ggx-aniso 0.367, 25.2 (worse).
  -> no single layout/map wins everywhere: `best` fits the three and keeps the one of least held-out error.
cosine weights: gold-paint PSNR 40.2 (better) but blue-fabric 0.193 / 42.8 and ggx-aniso 0.322 (worse): not used.
lam=auto: dense sources pick ~0.1 (gold-paint identical, ggx-aniso 0.321 -> 0.302) at 40-80 s per fit:
  not used for dense data; CURET held out (default grid, picks its top, 10): #5 0.367 -> 0.183,
  #12 0.277 -> 0.140, #30 0.137 -> 0.096: used for scattered data, on the wider SCATTERED_LAM_GRID.
refine=2 with lam=auto on CURET: #5 0.183 -> 0.180, #12 0.1405 -> 0.1399 (neutral): kept.
"""


@dataclass(frozen=True)
class Method:
    """One compared method.

    Attributes
    ----------
    name : str
        Registry key (``paper``, ``best``, ``svd1``, ...).
    description : str
        One line for tables and reports.
    family : {"homomorphic", "separable"}
        :func:`brdfactor.factor.fit` (a FactoredBRDF) or a baseline of
        :mod:`brdfactor.baselines` (a SeparableBRDF).
    options : dict
        Keyword arguments of the fit (homomorphic) or of ``Baseline.fit`` plus
        ``"baseline"`` (the baseline's registry name).
    reference : str
        The paper the method comes from.
    scattered_options : dict
        Overrides of ``options`` for scattered measured sources (few measurements,
        :func:`brdfactor.evaluation.evaluate.is_scattered`), e.g. λ by CV there.
    """

    name: str
    description: str
    family: str
    options: dict = field(default_factory=dict)
    reference: str = ""
    scattered_options: dict = field(default_factory=dict)

    def options_for(self, source) -> dict:
        """The fit options used for *source* (``options`` + ``scattered_options`` if it is scattered)."""
        if self.scattered_options:
            from .evaluate import is_scattered
            if is_scattered(source):
                return {**self.options, **self.scattered_options}
        return dict(self.options)

    def fit(self, source, seed: int = 0, *, samples=None, progress: bool = False):
        """Fit *source* (a BRDFSource or a spec) with this method.

        Parameters
        ----------
        source : BRDFSource or str
        seed : int
            Seeds sampling, folds and initialisation: same seed, same model.
        samples : None, int or SampleSet
            Homomorphic methods only: the fit samples (default: the measurements of
            a measured source, else 200 000 random pairs). Separable baselines
            sample the source on their texel grid and ignore it.
        progress : bool
            tqdm bars inside the fit.

        Returns
        -------
        FactoredBRDF or SeparableBRDF
            With ``meta["method"]`` and ``meta["fit_time_s"]`` (wall seconds).
        """
        from ..registry import open_source

        src = open_source(source)
        t0 = time.perf_counter()
        if self.family == "homomorphic":
            from ..factor.fit import fit

            opts = self.options_for(src)
            variants = opts.pop("select", None)
            n_sel = int(opts.pop("select_pairs", SELECT_PAIRS))
            if not variants:
                # validation=0: the evaluation does its own validation (evaluate.py)
                model = fit(src, seed=seed, samples=samples, validation=0, progress=progress, **opts)
            else:
                model = _select(src, seed, samples, progress, opts, variants, n_sel)
        else:
            from ..baselines import get_baseline

            opts = self.options_for(src)
            base = get_baseline(opts.pop("baseline"))
            if base.name == "lawrence2004-nmf":
                opts.setdefault("seed", seed)
            model = base.fit(src, texel_budget=TEXEL_BUDGET, **opts)
        model.meta["fit_time_s"] = time.perf_counter() - t0
        model.meta["method"] = self.name
        return model

    def to_dict(self) -> dict:
        return {"name": self.name, "description": self.description, "family": self.family,
                "options": dict(self.options), "scattered_options": dict(self.scattered_options),
                "reference": self.reference}


def _select(src, seed, samples, progress, opts, variants, n_sel):
    """Fit every variant of *opts*; keep the one of least held-out error (see ``SELECT_PAIRS``)."""
    from ..factor.fit import fit

    best, report = None, []
    for v in variants:
        m = fit(src, seed=seed, samples=samples, validation=n_sel, progress=progress, **{**opts, **v})
        val = m.meta["errors"].get("validation") or {}
        e = val.get("float") or {}
        score = float(e.get("rel_rms", float("inf")))
        report.append({"options": dict(v), "rel_rms": score, "kind": val.get("kind")})
        if best is None or score < best[0]:
            best = (score, m, dict(v))
    model = best[1]
    model.meta["selection"] = {"candidates": report, "selected": best[2],
                               "criterion": "held-out float rel RMS of the fit's "
                                            "own validation: fresh pairs independent of the evaluation's, "
                                            "or K-fold CV of the fit data for scattered sources"}
    return model


_MCCOOL = "McCool, Ang & Ahmad, SIGGRAPH 2001"
_KAUTZ = "Kautz & McCool, Eurographics Rendering Workshop 1999"
_LAWRENCE = "Lawrence, Rusinkiewicz & Ramamoorthi, SIGGRAPH 2004"

METHODS = {m.name: m for m in (
    Method("paper", f"homomorphic α·p(ωi)·q(h)·p(ωo), 32×32 parabolic, QMR, uniform weights, λ={PAPER_LAM}",
           "homomorphic", PAPER_OPTIONS, _MCCOOL),
    Method("paper-fast", "the paper's settings (λ=0.1, uniform, 32×32 parabolic pqp) with the direct "
           "solver: the same linear system as QMR, solved by Cholesky (for large batches)", "homomorphic",
           {**PAPER_OPTIONS, "solver": "fast"}, _MCCOOL),
    Method("best", "homomorphic at 2×32×32 texels: Gauss–Newton refinement, layout/map (pqp parabolic, "
           "pqp concentric, hd) chosen by held-out error; λ by CV for scattered data", "homomorphic",
           BEST_OPTIONS, _MCCOOL + " (+ brdfactor: selection, λ by CV, Gauss–Newton refinement)",
           BEST_SCATTERED),
    Method("svd1", "Kautz–McCool first SVD term g(ωi)·h(ωo), 2 textures 32×32", "separable",
           {"baseline": "kautz1999-svd", "terms": 1, "param": "wiwo"}, _KAUTZ),
    Method("svd-hd", "Kautz–McCool first SVD term in the half/difference frame g(h)·h(d), 32×32",
           "separable", {"baseline": "kautz1999-svd", "terms": 1, "param": "halfdiff"}, _KAUTZ),
    Method("svd-k", f"Kautz–McCool {SVD_TERMS}-term signed SVD in (ωi, ωo) at equal storage (16×16)",
           "separable", {"baseline": "kautz1999-svd", "terms": SVD_TERMS, "param": "wiwo"}, _KAUTZ),
    Method("normalized", "Kautz–McCool normalized decomposition (one positive term), 32×32",
           "separable", {"baseline": "kautz1999-normalized", "terms": 1, "param": "wiwo"}, _KAUTZ),
    Method("nmf", f"Lawrence et al. {NMF_TERMS}-term NMF in (ωi, ωo) at equal storage (16×16)",
           "separable", {"baseline": "lawrence2004-nmf", "terms": NMF_TERMS, "param": "wiwo"}, _LAWRENCE),
)}

#: the methods of a default comparison
DEFAULT_METHODS = ("paper", "best", "svd1", "svd-hd", "normalized", "nmf")


def get_method(name) -> Method:
    """A method by name (:data:`METHODS`); unknown names list the valid choices."""
    if isinstance(name, Method):
        return name
    if name not in METHODS:
        raise unknown_choice("method", name, METHODS)
    return METHODS[name]


def parse_methods(text) -> list:
    """``"paper,best"`` (or a list) -> list of :class:`Method` (validated; ``all`` = every one)."""
    if isinstance(text, str):
        names = [t.strip() for t in text.split(",") if t.strip()]
    else:
        names = list(text)
    if names == ["all"]:
        names = list(METHODS)
    out = []
    for n in names:
        m = get_method(n)
        if m not in out:
            out.append(m)
    if not out:
        from ..errors import InputError
        raise InputError("no method given (choose from: " + ", ".join(METHODS) + ")")
    return out
