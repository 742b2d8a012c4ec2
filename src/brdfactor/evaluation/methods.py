r"""The methods compared by the evaluation, all at **equal storage**.

The comparison point is the storage of the 2001 paper's ``pqp`` model at 32×32:
two textures, :data:`TEXEL_BUDGET` = 2 × 32 × 32 = 2048 texels per colour channel
(6 KiB at 8 bits per channel). Every method here is fitted within that budget:

=================  =====================================================================
``paper``          homomorphic factorization as in McCool, Ang & Ahmad 2001:
                   :math:`\alpha\,p(\omega_i)\,q(h)\,p(\omega_o)`, 32×32 parabolic maps,
                   uniform weights, the paper's QMR solver and a **fixed** λ =
                   :data:`PAPER_LAM`. The paper does not state its λ (nor its scaling);
                   0.1 is brdfactor's documented default of the dimensionless λ
                   (:mod:`brdfactor.factor.smoothness`), not a value from the paper.
``paper-fast``     ``paper`` with the direct (Cholesky) solver: the same system, the same
                   solution to the solvers' tolerance, much faster (used for batches).
``best``           this project's best settings at the same 2048 texels
                   (:data:`BEST_OPTIONS`, :data:`BEST_SCATTERED`; the study that chose
                   them: :data:`BEST_EVIDENCE`).
``svd1``           Kautz & McCool 1999: first SVD term, :math:`g(\omega_i)h(\omega_o)`,
                   two 32×32 textures.
``svd-hd``         the same in their Gram–Schmidt half/difference frame, :math:`g(h)h(d)`.
``svd-k``          :data:`SVD_TERMS` signed SVD terms at equal storage (16×16 textures).
``svd-k-hd``       the same in the half/difference frame.
``normalized``     Kautz & McCool's normalized decomposition (one positive term, 32×32);
``normalized-hd``  the same in the half/difference frame.
``nmf``            Lawrence, Rusinkiewicz & Ramamoorthi 2004: :data:`NMF_TERMS`-term
                   non-negative factorization at equal storage (16×16 textures), in (ωi, ωo);
``nmf-vh``         the same in the paper's own view/half-vector parameterisation (ωo, h);
``nmf-hd``         the same in the half/difference frame (h, d) — on dense data the
                   strongest of the three (gold-paint sphere PSNR 31.8 dB vs 26.5 and 15.6).
``ggx1``           what users pick instead, **at its own storage** (a dozen float32
                   numbers, no textures): Lambert + one GGX lobe fitted in log space
                   (Ngan et al. 2005; :mod:`brdfactor.baselines.ngan2005`), anisotropic
                   (αx, αy) when the source is;
``ggx2``           the same with two GGX lobes.
``npf``            Bagher, Snyder & Nowrouzezahrai 2016's non-parametric factor microfacet
                   model, **at its own storage** (90-entry D, F, G tables per channel, log8):
                   :mod:`brdfactor.baselines.bagher2016`; isotropic sources only.
=================  =====================================================================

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

from ..base.registry import Registry
from ..baselines import get_baseline
from ..baselines.bagher2016 import REFERENCE as _BAGHER
from ..baselines.bagher2016 import fit_bagher2016
from ..baselines.ngan2005 import REFERENCE as _NGAN
from ..baselines.ngan2005 import fit_ngan2005
from ..errors import InputError
from ..factor.auto import SCATTERED as AUTO_SCATTERED
from ..factor.auto import auto_fit
from ..factor.config import FitConfig
from ..factor.fit import fit as fit_factors
from ..base.source import require_source
from ._scattered import is_scattered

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

#: Settings of ``best`` for analytic and dense measured sources: log interpolation (the
#: model the linear system solves exactly; stored as log8), and layout × map × λ chosen
#: per material among :data:`BEST_VARIANTS` by the fit's own held-out error (fresh pairs
#: independent of the evaluation's; criterion :data:`SELECT_METRIC` of the 8-bit model,
#: the fit's own log-space objective). See :data:`BEST_EVIDENCE`.
BEST_VARIANTS = [{"layout": lay, "map": mp, "lam": lam}
                 for lay in ("pqp", "hd") for mp in ("parabolic", "concentric") for lam in (0.01, 0.1, 1.0)]
#: the held-out error that ``select`` minimises: (storage, metric)
SELECT_METRIC = ("8bit", "log_rmse")
#: ``best`` is exactly ``brdfactor fit --auto`` at the default budget (:mod:`brdfactor.factor.auto`):
#: the candidate of least held-out error among 2-D products, polar factors, kd and sums of
#: products; λ by CV of the pqpd product for scattered sources. (``BEST_VARIANTS`` was its
#: selection until brdfactor 0.3: pqp/hd × parabolic/concentric × λ, one product.)
BEST_OPTIONS = {"auto": True}
#: λ grid of ``best`` on scattered data (:data:`brdfactor.factor.auto.SCATTERED`: 0.5 and 1, where
#: the held-out rel RMS of the pqpd product on the measurements plus interpolant pairs is least on
#: CURET 1, 11, 16, 36, 41, 51; the hd product preferred about 3; without the pairs, brdfactor
#: ≤ 0.4 used 3 … 300).
SCATTERED_LAM_GRID = AUTO_SCATTERED["lam_grid"]
#: Overrides of ``best`` for scattered measured sources (CURET): none — ``fit --auto`` itself
#: (:func:`brdfactor.factor.auto.fit_scattered`): the pqpd product of parabolic maps (26² within
#: the default budget; the hd product of 32² maps until session 7) fitted to the
#: training measurements plus down-weighted pairs of *their* interpolant (the
#: :class:`~brdfactor.evaluation.evaluate.TrainingSource` of the evaluation's folds), λ and the
#: pairs' weight by 3-fold CV on those measurements only (nested inside the evaluation's K-fold
#: CV), no layout selection (a nested CV per variant would multiply the cost by the number of
#: variants; see :data:`BEST_EVIDENCE`).
BEST_SCATTERED = AUTO_SCATTERED  # what fit --auto does on scattered data
#: The study behind brdfactor 0.2's ``best`` (one product, before ``fit --auto``; its log
#: interpolation, log8 storage and held-out selection carried over into the auto candidates).
#: ``evaluation/tests/study_best.py`` reproduces it (50 000 fit pairs, 20 000 validation pairs,
#: each model in its own 8-bit storage) with today's ``best`` beside it:
BEST_EVIDENCE = """\
Study of 2026-12-14 (50 000 fit pairs, 20 000 fresh validation pairs, 8-bit storage):
validation rel RMS / log RMSE of the stored model. OLD = the paper's linear lookups with
2 Gauss-Newton steps (brdfactor 0.1's best) at unorm8; NEW = log interpolation, log8,
layout/map/lambda selected by held-out log RMSE:
  ggx-aniso 0.558/3.43 -> 0.088/0.097 (pqp parabolic 0.01); nbrdf chrome 0.421/0.913 -> 0.235/0.204 (hd),
  blue-fabric 0.180/0.187 -> 0.133/0.095 (hd), gold-paint 0.120/0.143 -> 0.104/0.098 (hd),
  brass 15.9/2.28 -> 5.38/0.403 (hd), black-phenolic 4.38/0.399 -> 8.42/0.232 (hd; pqp concentric
  lambda 1 has the lower rel RMS, 3.77/0.359), specular-red-phenolic 0.174/0.215 -> 0.170/0.177;
  rgl chm_mint 60.1/1.06 -> 25.6/0.737, aurora_white 45.8/1.24 -> 39.1/0.619,
  irid_flake_paint1_fine 807/3.09 -> 237/1.18 (all hd).
Log interpolation alone (pqp parabolic lambda 0.1, float): ggx-aniso 0.326 -> 0.087 rel RMS (the
linear lookup of the same texels was the surrogate gap Gauss-Newton partly closed, 0.178).
log8 vs unorm8 of the same model: texels < 1/510 of the max no longer round to 0 (chm_mint q
spans 1e-11..1: unorm8 log RMSE 1.01, log8 0.79, float 0.79).
Selected in the batches (nbrdf 50, rgl 7): hd concentric 0.01 36, hd parabolic 0.01 13, hd parabolic
  0.1 4, pqp parabolic 0.1 2 / 0.01 1, pqp concentric 0.01 1. lambda below 0.01 changes nothing (hd
  concentric, 3e-4 .. 0.01: gold-paint 0.099 log RMSE throughout, chrome 0.206 -> 0.204, ggx-aniso 0.210 -> 0.208).
Scattered data (CURET): lambda by 3-fold CV on SCATTERED_LAM_GRID (the default grid's top, 10,
was still improving on samples 1, 5, 12, 30, 45, 61), log interpolation. 5-fold held-out
rel RMS / log RMSE, pqp -> hd (nmf for reference): #1 0.202/0.224 -> 0.103/0.108 (0.127/0.119),
#5 0.176/0.209 -> 0.274/0.259 (0.552/0.297), #12 0.130/0.159 -> 0.086/0.100 (0.142/0.146),
#30 0.096/0.101 -> 0.101/0.100 (0.101/0.108), #45 0.106/0.119 -> 0.085/0.087 (0.102/0.113),
#61 0.808/0.406 -> 0.606/0.375 (1.17/0.538): hd. Fitting the Shepard interpolant at 50 000
pairs instead of the measurements (what the separable baselines see) was worse on 5 of 6.
Session 7 (with the interpolant pairs, fit_scattered's own 5-fold held-out rel RMS): pqpd 26²
against hd 32² on CURET 1, 6, ..., 56: median 0.062 against 0.098 (11 of 12 better; λ (2, 4)
for both), then λ (0.5, 1) for pqpd: 1 0.068 -> 0.067, 11 0.060 -> 0.058, 16 0.062 -> 0.057,
36 0.071 -> 0.070, 41 0.156 -> 0.155, 51 0.061 -> 0.057 (hd 0.057): pqpd, λ (0.5, 1).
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
    family : {"homomorphic", "separable", "analytic-fit", "npf"}
        :func:`brdfactor.factor.fit` (a FactoredBRDF), a baseline of
        :mod:`brdfactor.baselines` (a SeparableBRDF), an analytic model fitted by
        :func:`brdfactor.baselines.ngan2005.fit_ngan2005` (a MicrofacetFit), or the tabulated
        microfacet model of :func:`brdfactor.baselines.bagher2016.fit_bagher2016` (an NPFModel).
    options : dict
        Keyword arguments of the fit (homomorphic, analytic-fit) or of ``Baseline.fit``
        plus ``"baseline"`` (the baseline's registry name).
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
        if self.scattered_options and is_scattered(source):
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
            Homomorphic, analytic-fit and npf methods: the fit samples (default: the
            measurements of a measured source, else 200 000 random pairs, 50 000 for
            analytic fits, 100 000 for npf). Separable baselines sample the source on
            their texel grid and ignore it.
        progress : bool
            tqdm bars inside the fit.

        Returns
        -------
        FactoredBRDF, SeparableBRDF, MicrofacetFit or NPFModel
            With ``meta["method"]`` and ``meta["fit_time_s"]`` (wall seconds).
        """
        src = require_source(source, f"method {self.name}")
        t0 = time.perf_counter()
        if self.family == "homomorphic":
            model = self._fit_homomorphic(src, seed, samples, progress)
        elif self.family == "analytic-fit":
            model = fit_ngan2005(src, seed=seed, samples=samples, progress=progress, **self.options_for(src))
        elif self.family == "npf":
            model = fit_bagher2016(src, seed=seed, samples=samples, progress=progress, **self.options_for(src))
        else:
            model = self._fit_separable(src, seed)
        model.meta["fit_time_s"] = time.perf_counter() - t0
        model.meta["method"] = self.name
        return model

    def _fit_homomorphic(self, src, seed, samples, progress):
        """A FactoredBRDF of *src*: one fit, ``fit --auto``, or the best of the ``select`` variants."""
        opts = self.options_for(src)
        if opts.pop("auto", False):
            # validation=0: the evaluation does its own validation (evaluate.py)
            return auto_fit(src, FitConfig(seed=seed, validation=0), samples=samples, progress=progress)
        variants = opts.pop("select", None)
        n_sel = int(opts.pop("select_pairs", SELECT_PAIRS))
        if not variants:
            # validation=0: the evaluation does its own validation (evaluate.py)
            return fit_factors(src, seed=seed, samples=samples, validation=0, progress=progress, **opts)
        return _select(src, seed, samples, progress, opts, variants, n_sel)

    def _fit_separable(self, src, seed):
        """A SeparableBRDF of *src* by the baseline named in ``options``, at :data:`TEXEL_BUDGET`."""
        opts = self.options_for(src)
        base = get_baseline(opts.pop("baseline"))
        if base.seeded:
            opts.setdefault("seed", seed)
        return base.fit(src, texel_budget=TEXEL_BUDGET, **opts)

    def to_dict(self) -> dict:
        return {"name": self.name, "description": self.description, "family": self.family,
                "options": dict(self.options), "scattered_options": dict(self.scattered_options),
                "reference": self.reference}


def _select(src, seed, samples, progress, opts, variants, n_sel):
    """Fit every variant of *opts*; keep the one of least held-out error (see ``SELECT_PAIRS``)."""
    best, report = None, []
    for v in variants:
        m = fit_factors(src, seed=seed, samples=samples, validation=n_sel, progress=progress, **{**opts, **v})
        val = m.meta["errors"].get("validation") or {}
        e = val.get(SELECT_METRIC[0]) or val.get("float") or {}  # CV reports float only
        score = float(e.get(SELECT_METRIC[1], float("inf")))
        report.append({"options": dict(v), SELECT_METRIC[1]: score, "kind": val.get("kind")})
        if best is None or score < best[0]:
            best = (score, m, dict(v))
    model = best[1]
    model.meta["selection"] = {"candidates": report, "selected": best[2],
                               "criterion": f"held-out {SELECT_METRIC[1]} ({SELECT_METRIC[0]}) of the "
                                            "fit's own validation: fresh pairs independent of the "
                                            "evaluation's, or K-fold CV of the fit data for scattered sources"}
    return model


_MCCOOL = "McCool, Ang & Ahmad, SIGGRAPH 2001"
_KAUTZ = "Kautz & McCool, Eurographics Rendering Workshop 1999"
_LAWRENCE = "Lawrence, Rusinkiewicz & Ramamoorthi, SIGGRAPH 2004"


def _separable(name, description, baseline, terms, param, reference) -> Method:
    """A separable baseline method: *baseline* (registry name) with *terms* in *param*."""
    return Method(name, description, "separable", {"baseline": baseline, "terms": terms, "param": param},
                  reference)


#: name -> :class:`Method`, every compared method
METHODS = Registry("method", (
    Method("paper", f"homomorphic α·p(ωi)·q(h)·p(ωo), 32×32 parabolic, QMR, uniform weights, λ={PAPER_LAM}",
           "homomorphic", PAPER_OPTIONS, _MCCOOL),
    Method("paper-fast", "the paper's settings (λ=0.1, uniform, 32×32 parabolic pqp) with the direct "
           "solver: the same linear system as QMR, solved by Cholesky (for large batches)", "homomorphic",
           {**PAPER_OPTIONS, "solver": "fast"}, _MCCOOL),
    Method("best", "brdfactor fit --auto within 6,204 B (the paper's 2×32×32): 2-D products, polar (1-D) "
           "factors, an additive kd and sums of products, chosen by held-out error; log8 textures; for "
           "scattered data the hd product fitted to the measurements plus down-weighted pairs of their "
           "interpolant, λ and that weight by CV", "homomorphic", BEST_OPTIONS,
           _MCCOOL + " (+ brdfactor: log interpolation, log8, polar factors, kd, sums, selection)"),
    _separable("svd1", "Kautz–McCool first SVD term g(ωi)·h(ωo), 2 textures 32×32",
               "kautz1999-svd", 1, "wiwo", _KAUTZ),
    _separable("svd-hd", "Kautz–McCool first SVD term in the half/difference frame g(h)·h(d), 32×32",
               "kautz1999-svd", 1, "halfdiff", _KAUTZ),
    _separable("svd-k", f"Kautz–McCool {SVD_TERMS}-term signed SVD in (ωi, ωo) at equal storage (16×16)",
               "kautz1999-svd", SVD_TERMS, "wiwo", _KAUTZ),
    _separable("svd-k-hd", f"Kautz–McCool {SVD_TERMS}-term signed SVD in the half/difference frame at "
               "equal storage (16×16)", "kautz1999-svd", SVD_TERMS, "halfdiff", _KAUTZ),
    _separable("normalized", "Kautz–McCool normalized decomposition (one positive term), 32×32",
               "kautz1999-normalized", 1, "wiwo", _KAUTZ),
    _separable("normalized-hd", "Kautz–McCool normalized decomposition in the half/difference frame, 32×32",
               "kautz1999-normalized", 1, "halfdiff", _KAUTZ),
    _separable("nmf", f"Lawrence et al. {NMF_TERMS}-term NMF in (ωi, ωo) at equal storage (16×16)",
               "lawrence2004-nmf", NMF_TERMS, "wiwo", _LAWRENCE),
    _separable("nmf-vh", f"Lawrence et al. {NMF_TERMS}-term NMF in their view/half-vector parameterisation "
               "(ωo, h) at equal storage (16×16)", "lawrence2004-nmf", NMF_TERMS, "viewhalf", _LAWRENCE),
    _separable("nmf-hd", f"{NMF_TERMS}-term NMF in the Gram–Schmidt half/difference frame (h, d) at equal "
               "storage (16×16): the strongest NMF here on dense data", "lawrence2004-nmf", NMF_TERMS,
               "halfdiff", _LAWRENCE),
    Method("ggx1", "Lambert + 1 GGX lobe (height-correlated Smith, Schlick; anisotropic when the source is), "
           "RGB, fitted in log space from several starts: what users pick instead (own storage)",
           "analytic-fit", {"lobes": 1}, _NGAN),
    Method("ggx2", "Lambert + 2 GGX lobes, fitted in log space from several starts and from the 1-lobe fit "
           "(own storage)", "analytic-fit", {"lobes": 2}, _NGAN),
    Method("npf", "non-parametric factor microfacet model kd + ks·D(θh)·F(θd)·G(θi)·G(θo)/(4 cosθi cosθo): "
           "90-entry tables per channel (log8), fitted in log space; isotropic sources only (own storage)",
           "npf", {}, _BAGHER),
), key=lambda m: m.name, describe=lambda m: m.description)

#: the methods of a default comparison (a report's default is
#: :data:`brdfactor.evaluation.report.REPORT_METHODS`)
COMPARISON_METHODS = ("paper", "best", "svd1", "svd-hd", "normalized", "nmf")


def get_method(name) -> Method:
    """A method by name (:data:`METHODS`); unknown names list the valid choices."""
    if isinstance(name, Method):
        return name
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
        raise InputError("no method given (choose from: " + ", ".join(METHODS) + ")")
    return out
