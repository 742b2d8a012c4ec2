r"""The results report: one static, offline HTML page comparing factorizations.

:func:`build_report` fits every comparison method (:mod:`brdfactor.evaluation.methods`:
the homomorphic factorization of McCool, Ang & Ahmad 2001 and the separable baselines
at equal storage) to each material and writes ``DIR/index.html`` with its figures in
``DIR/img/`` (PNG, relative links, inline CSS, no script, no external resource):

* the factor maps p′, q′ and α of the homomorphic fit (the paper's results figure,
  :func:`brdfactor.plot.factors.plot_factor_maps`);
* BRDF slices, exact vs each approximation, at θi = 0°, 30°, 60°, 75°
  (:func:`.figures.plot_slices`);
* validation relative RMS of the homomorphic fit against λ and resolution
  (:func:`.figures.plot_sweeps`);
* exact | approximation | ꟻLIP error renders of a ray-traced sphere (CPU; and of the
  Venus mesh, through the GPU's G-buffer, when a GPU adapter exists)
  (:func:`.figures.plot_renders`);
* the metrics table (validation relative RMS, in full and trimmed of the worst 0.1 % of
  the pairs, log RMSE, cosine-weighted RMSE, image
  PSNR and ꟻLIP on the sphere, storage bytes at 8 bit, fit time), best per column
  highlighted; and ``DIR/report.json`` with the same numbers.

The numbers are those of :mod:`brdfactor.evaluation.evaluate`: BRDF errors of the
approximation as stored (each model's 8-bit storage) on fresh validation pairs, or K-fold held-out
measurements for scattered data (``cross_validated_evaluate``); image errors on its
scene (camera, lights, G-buffers), shaded here once for both the figures and the table.

Everything is built in a temporary folder beside ``DIR``; when every file is written
the images are moved into ``DIR/img`` and ``index.html`` last (a new ``DIR`` is
renamed into place whole), so a failure never leaves a half-written page. Sources
are all opened first: a bad spec fails before anything is written.
"""
from __future__ import annotations

import contextlib
import datetime
import html
import json
import os
import platform
import re
import shutil
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

import brdfactor

from .._io import write_text_atomic
from .._json import read_json_file
from .._progress import progress_bar
from ..bench.storage import plot as plot_storage
from ..errors import BRDFactorError, FileFormatError, InputError
from ..factor.fit import fit
from ..factor.model import FactoredBRDF
from ..plot.factors import alpha_swatch, plot_factor_maps
from ..registry import open_source
from ..render.images import heatmap
from ..render.metrics import flip, psnr
from ..render.reference import shade_gbuffer
from . import figures
from .batch import IMAGE_SIDE, MAX_PAIRS, VALIDATION_PAIRS, check_int, check_output_folder, resolve_spec
from .evaluate import (_Stored, cross_validated_evaluate, evaluate, gbuffer, image_shape, is_scattered, scene,
                       stored_8bit)
from .methods import parse_methods

#: the methods of a report when none are named
REPORT_METHODS = ("paper", "best", "svd1", "normalized")
#: the Venus is rendered at this multiple of the image size and its figure cropped to the
#: statue (a slim figure covers ~12 % of the sphere's frame)
VENUS_SCALE = 2
#: λ sweep of the homomorphic fit
LAMS = (0.001, 0.01, 0.1, 1.0, 10.0)
#: resolution sweep of the homomorphic fit
RESOLUTIONS = (8, 16, 32, 64)
#: λ of the resolution sweep and resolution of the λ sweep
SWEEP_LAM = 0.1
SWEEP_RESOLUTION = 32
#: steps per material (the progress bar counts these)
STEPS = ("fit", "metrics", "factor maps", "slices", "sweeps", "renders")
#: metrics table columns: key, header, format, better ("min" | "max")
COLUMNS = (("rel_rms", "rel RMS", "{:.4f}", "min"), ("rel_rms_trim", "rel RMS trimmed", "{:.4f}", "min"),
           ("log_rmse", "log RMSE", "{:.4f}", "min"),
           ("cos_rmse", "cos RMSE (sr⁻¹)", "{:.4g}", "min"), ("psnr", "PSNR (dB)", "{:.2f}", "max"),
           ("flip", "ꟻLIP", "{:.4f}", "min"), ("storage_bytes", "storage (bytes)", "{:,d}", "min"),
           ("fit_s", "fit time (s)", "{:.2f}", "min"))


# -- fitting, metrics, renders ---------------------------------------------------------------------
def fit_and_measure(source, method, *, seed, samples, validation, k=5, size=256):
    """Fit *method* and take its BRDF metrics (:mod:`.evaluate`: fresh validation pairs,
    or K-fold held-out measurements — and the held-out sphere image at *size* — for a
    scattered source). -> ``(result, model)``."""
    if is_scattered(source):
        return cross_validated_evaluate(source, method, k=k, seed=seed, images=(), image_size=size,
                                        held_out_images=("sphere",))
    t0 = time.perf_counter()
    model = method.fit(source, seed=seed,
                       samples=samples if method.family == "homomorphic" else None)
    model.meta.setdefault("fit_time_s", time.perf_counter() - t0)
    return evaluate(source, model, validation=validation, seed=seed, images=()), model


def render_rows(gb, camera, lights, source, approxs: dict):
    """Shade the exact source and each approximation (as stored: its 8-bit storage, values
    clamped to ≥ 0) on one G-buffer, and compare them as :func:`.evaluate.image_metrics`
    does. -> ``(exact image, [(name, image, ꟻLIP heat map, {"psnr", "flip"})])``."""
    _, ex = shade_gbuffer(gb, camera, lights, source)
    rows = []
    for name, ap in approxs.items():
        _, im = shade_gbuffer(gb, camera, lights, _Stored(ap, stored_8bit(ap)))
        mean, fmap = flip(ex, im, gb.mask)  # = compare()'s psnr_masked, flip_masked
        rows.append((name, im, heatmap(np.where(gb.mask, fmap, 0.0), vmax=1.0),
                     {"psnr": psnr(ex, im, gb.mask), "flip": mean}))
    return ex, rows


# -- the report -----------------------------------------------------------------------------------
def _slug(text, used):
    s = re.sub(r"[^A-Za-z0-9_.-]+", "_", str(text)).strip("._")[:48] or "material"
    base, k = s, 2
    while s in used:
        s, k = f"{base}-{k}", k + 1
    used.add(s)
    return s


def provenance(settings: dict) -> dict:
    d = {"brdfactor": brdfactor.__version__,
         "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC"),
         "machine": f"{platform.node()} — {platform.platform()}, {os.cpu_count()} CPUs",
         "python": platform.python_version(), "numpy": np.__version__}
    d.update(settings)
    return d


def _sweep_error(source, seed, samples, validation, **kw) -> float:
    """Validation relative RMS of one homomorphic fit (8-bit textures on fresh pairs; for
    scattered data the fit's own K-fold held-out figure, float textures); NaN if it fails."""
    try:
        if is_scattered(source):  # the fit's own K-fold held-out error
            fac = fit(source, layout="pqp", seed=seed, progress=False, validation=1, **kw)
            return float(fac.meta["errors"]["validation"]["float"]["rel_rms"])
        fac = fit(source, layout="pqp", samples=samples, seed=seed, validation=0, progress=False, **kw)
        return float(evaluate(source, fac, validation=validation, seed=seed, images=())["rel_rms"])
    except BRDFactorError:
        return float("nan")


def sweeps(source, *, seed=0, samples=50_000, validation=20_000, lams=LAMS, resolutions=RESOLUTIONS,
           lam=SWEEP_LAM, resolution=SWEEP_RESOLUTION):
    """Errors of the homomorphic fit (``fast`` solver) over λ at *resolution* and over
    resolution at *lam*: ``{"lam", "lam_rel_rms", "resolution", "resolution_rel_rms"}``."""
    lam_err = [_sweep_error(source, seed, samples, validation, resolution=resolution, lam=l) for l in lams]
    res_err = []
    for r in resolutions:
        if r == resolution and lam in lams:
            res_err.append(lam_err[list(lams).index(lam)])
        else:
            res_err.append(_sweep_error(source, seed, samples, validation, resolution=r, lam=lam))
    return {"lam": list(lams), "lam_rel_rms": lam_err, "resolution": list(resolutions),
            "resolution_rel_rms": res_err}


@dataclass(frozen=True)
class ReportOptions:
    """What :func:`build_report` fits, measures and draws (its keyword arguments).

    Attributes
    ----------
    methods : str or list, optional
        Method names of :mod:`.methods` (default :data:`REPORT_METHODS`).
    size : int or (width, height)
        Size of the rendered images (pixels), each side 16..4096.
    gpu : bool
        Also render the Venus mesh when a GPU adapter exists.
    seed : int
        Seeds sampling, folds and validation.
    samples : int or None
        Random pairs of the homomorphic fits of analytic / dense sources (None: the
        methods' own default, 200 000; the sweeps then use 50 000).
    validation : int
        Fresh random direction pairs on which each stored model is compared with an
        analytic or dense source (:data:`~.batch.VALIDATION_PAIRS`, as ``batch`` and
        ``fit``); scattered sources are compared on K-fold held-out measurements.
    lams, resolutions : sequences
        The sweeps of the homomorphic fit; ``do_sweeps=False`` skips them.
    progress : bool
        A progress bar over the steps (:data:`STEPS`) of every material.
    """

    methods: object = None
    size: object = 256
    gpu: bool = True
    seed: int = 0
    samples: int | None = 50_000
    validation: int = VALIDATION_PAIRS
    lams: tuple = LAMS
    resolutions: tuple = RESOLUTIONS
    do_sweeps: bool = True
    progress: bool = True
    storage: object = None

    def checked(self) -> "ReportOptions":
        """These options validated (InputError naming the command-line option); a copy with
        ``size`` as ``(width, height)``."""
        w, h = image_shape(self.size)
        for side in (w, h):
            check_int(side, "--size", *IMAGE_SIDE, "image width and height in pixels")
        lams = tuple(float(x) for x in self.lams)
        if not all(np.isfinite(x) and x >= 0 for x in lams):
            raise InputError(f"report: the λ sweep must be finite values >= 0, got {self.lams}")
        res = tuple(check_int(r, "report: sweep resolution", 2, 256) for r in self.resolutions)
        storage = None if self.storage is None else read_storage_records(self.storage)
        return replace(self, size=(w, h), lams=lams, resolutions=res, storage=storage,
                       seed=check_int(self.seed, "--seed", 0, 2 ** 63 - 1),
                       validation=check_int(self.validation, "--validation", 1, MAX_PAIRS, "fresh validation pairs"),
                       samples=None if self.samples is None else check_int(
                           self.samples, "--samples", 1, MAX_PAIRS, "fit pairs of the homomorphic methods"))


@dataclass(frozen=True)
class _Plan:
    """Everything settled before the first fit: options, methods, opened sources, scenes."""

    options: ReportOptions
    methods: list
    sources: list  # (spec, BRDFSource)
    size: tuple  # (width, height)
    camera: object
    lights: list
    scenes: list  # (scene name, G-buffer, note, camera)
    venus_note: str


@dataclass
class _Work:
    """One material in progress: its source, slug, folder, fits and the record being built."""

    src: object
    slug: str
    tmp: Path
    mat: dict
    approxs: dict = field(default_factory=dict)
    results: dict = field(default_factory=dict)


def build_report(sources, out, options: ReportOptions | None = None, **kwargs) -> dict:
    """Fit, evaluate and draw every material; write ``out/index.html`` (module doc).

    Parameters
    ----------
    sources : list of specs or BRDFSource
        Anything :func:`brdfactor.open_source` accepts.
    out : str or Path
        Output folder (created; an existing ``index.html`` and its images are replaced).
    options : ReportOptions, optional
        Methods, image size, sweeps, ...; its fields may also be given as keyword
        arguments (``methods=``, ``size=``, ``gpu=``, ``seed=``, ``samples=``,
        ``validation=``, ``lams=``, ``resolutions=``, ``do_sweeps=``, ``progress=``),
        which override those of *options*.

    Returns
    -------
    dict
        ``index`` (path), ``materials`` (per material: metrics of each method, images),
        ``provenance``, ``total_s``.
    """
    opts = (replace(options, **kwargs) if options is not None else ReportOptions(**kwargs)).checked()
    t_all = time.perf_counter()
    out, plan = _plan(sources, out, opts)
    prov = provenance(_settings(sources, plan))
    materials = _build(plan, out, prov, t_all)
    return {"index": out / "index.html", "materials": materials, "provenance": prov,
            "total_s": time.perf_counter() - t_all}


def _plan(sources, out, opts: ReportOptions):
    """Check the arguments and the output folder, and open every source (a bad spec fails
    before anything is written; a material named twice is an error); set up the cameras,
    lights and G-buffers. -> ``(out, _Plan)``."""
    if isinstance(sources, (str, os.PathLike)):
        sources = [sources]
    if not sources:
        raise InputError("report: no SOURCE given (file, PATH#MEMBER, preset or MODEL:param=value,...)")
    meths = parse_methods(REPORT_METHODS if opts.methods is None else opts.methods)
    out = check_output_folder(out, "report.json", "brdfactor report")
    srcs = [open_source(s) for s in sources]
    _check_distinct(sources)
    size = opts.size
    cam, lights = scene(size)
    scenes = [("sphere", *gbuffer("sphere", size), cam)]
    venus_note = "not rendered (--no-gpu)"
    if opts.gpu:
        vsize = tuple(VENUS_SCALE * x for x in size)
        gb, venus_note = gbuffer("venus", vsize)
        if gb is not None:
            venus_note += f", {vsize[0]}×{vsize[1]} pixels, shown cropped to the statue"
            scenes.append(("venus", gb, venus_note, scene(vsize)[0]))
    return out, _Plan(opts, meths, list(zip(sources, srcs)), size, cam, lights, scenes, venus_note)


def _check_distinct(sources):
    """Refuse a material given twice, by any spelling (``abrdf.dat#5``, ``abrdf.dat#leather``)."""
    seen = {}
    for s in sources:
        if not isinstance(s, (str, os.PathLike)):
            continue
        identity, mat = resolve_spec(os.fspath(s))
        if identity in seen:
            raise InputError(f"duplicate source: {os.fspath(s)!r} is the same material as {seen[identity]!r} "
                             f"({mat.spec}); give each material once")
        seen[identity] = os.fspath(s)


def _settings(sources, plan: _Plan) -> dict:
    """The report's settings, as the provenance table shows them."""
    o = plan.options
    return {"sources": ", ".join(map(str, sources)), "methods": ", ".join(m.name for m in plan.methods),
            "image size": f"{plan.size[0]}×{plan.size[1]}", "seed": o.seed,
            "fit samples (homomorphic)": "method default" if o.samples is None else f"{o.samples:,}",
            "validation pairs": f"{o.validation:,}", "Venus": plan.venus_note}


def _build(plan: _Plan, out: Path, prov: dict, t_all: float) -> list:
    """Every material's figures and record, built in a temporary folder beside *out*,
    then published (:func:`_publish`). -> the materials' records."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.report-", dir=out.parent))
    except OSError as exc:
        raise InputError(f"{out}: cannot write there ({exc.strerror or exc})") from None
    materials = []
    try:
        with progress_bar(plan.options.progress, total=len(plan.sources) * len(STEPS), desc="report",
                          unit="step", leave=True) as bar:
            (tmp / "img").mkdir()
            used = set()
            for spec, src in plan.sources:
                materials.append(_material(plan, _new_work(spec, src, _slug(src.name, used), tmp), bar))
            if plan.options.storage is not None:  # error vs storage, from `brdfactor bench storage`
                path, records = plan.options.storage
                plot_storage(records, tmp / STORAGE_FIGURE)
                prov["error vs storage"] = f"{path} ({len({r['source'] for r in records})} sources)"
            prov["report time"] = f"{time.perf_counter() - t_all:.1f} s"
            write_text_atomic(tmp / "report.json", json.dumps({"provenance": prov, "materials": materials},
                                                              indent=2, default=str) + "\n")
            write_text_atomic(tmp / "index.html", render_html(prov, materials,
                                                              storage=plan.options.storage is not None))
            _publish(tmp, out)
    finally:
        with contextlib.suppress(FileNotFoundError):
            shutil.rmtree(tmp)
    return materials


def _new_work(spec, src, slug: str, tmp: Path) -> _Work:
    """A material's empty record (the keys in the order of ``report.json``)."""
    mat = {"name": src.name, "spec": str(spec), "slug": slug, "methods": {}, "images": {},
           "isotropic": bool(getattr(src, "isotropic", True)), "notes": []}
    return _Work(src, slug, tmp, mat)


def _material(plan: _Plan, work: _Work, bar) -> dict:
    """Run the steps (:data:`STEPS`) of one material, advancing *bar*; -> its record."""
    for label, stage in _STAGES.items():
        bar.set_postfix_str(f"{work.src.name}: {label}")
        stage(plan, work)
        bar.update(1)
    return work.mat


def _stage_fit(plan: _Plan, work: _Work):
    """Fit every method and take its BRDF metrics."""
    o = plan.options
    for m in plan.methods:
        work.results[m.name], work.approxs[m.name] = fit_and_measure(
            work.src, m, seed=o.seed, samples=o.samples, validation=o.validation, size=plan.size)


def _stage_metrics(plan: _Plan, work: _Work):
    """The table's figures of each method, and the validation set's name."""
    for m in plan.methods:
        r = work.results[m.name]
        work.mat["methods"][m.name] = {
            "description": m.description, "rel_rms": r.get("rel_rms"), "rel_rms_trim": r.get("rel_rms_trim"),
            "log_rmse": r.get("log_rmse"),
            "cos_rmse": r.get("cos_rmse"), "max_rel": r.get("max_rel"),
            "rel_rms_float": r.get("rel_rms_float"), "storage_bytes": r.get("storage_bytes"),
            "fit_s": r.get("fit_time_s"), "psnr_heldout": r.get("psnr_sphere_heldout")}
        fac = work.approxs[m.name]
        if isinstance(fac, FactoredBRDF):
            work.mat["methods"][m.name]["alpha"] = [float(a) for a in fac.alphas[0]]  # the swatch: term 1
            if len(fac.alphas) > 1 or fac.has_kd:
                work.mat["methods"][m.name]["formula"] = fac.formula()
    work.mat["validation"] = work.results[plan.methods[0].name]["validation"].get("kind", "")


def _stage_factor_maps(plan: _Plan, work: _Work):
    """The factor maps of the first homomorphic fit (a note when there is none)."""
    fac = next((a for a in work.approxs.values() if isinstance(a, FactoredBRDF)), None)
    if fac is None:
        work.mat["notes"].append("no homomorphic method among those compared: no factor maps")
        return
    p = f"img/{work.slug}-factors.png"
    fig = plot_factor_maps(fac, work.tmp / p, title=f"{work.src.name}: factor maps of "
                           f"'{fac.meta.get('method', 'homomorphic')}' (p′, q′ and α)")
    figures._plt().close(fig)
    work.mat["images"]["factors"] = p


def _stage_slices(plan: _Plan, work: _Work):
    """BRDF slices, exact vs each approximation."""
    p = f"img/{work.slug}-slices.png"
    figures.plot_slices(work.src, work.approxs, work.tmp / p, title=f"{work.src.name}: exact vs "
                        "approximations (luminance, plane of incidence)")
    work.mat["images"]["slices"] = p


def _stage_sweeps(plan: _Plan, work: _Work):
    """Error of the homomorphic fit against λ and resolution (unless ``do_sweeps`` is off)."""
    o = plan.options
    if not o.do_sweeps:
        return
    sw = sweeps(work.src, seed=o.seed, samples=o.samples or 50_000, validation=o.validation,
                lams=o.lams, resolutions=o.resolutions)
    p = f"img/{work.slug}-sweeps.png"
    figures.plot_sweeps(sw["lam"], sw["lam_rel_rms"], sw["resolution"], sw["resolution_rel_rms"],
                        work.tmp / p, lam_used=SWEEP_LAM,
                        title=f"{work.src.name}: homomorphic pqp fit (fast solver), validation rel RMS")
    work.mat["images"]["sweeps"] = p
    work.mat["sweeps"] = sw


def _stage_renders(plan: _Plan, work: _Work):
    """Exact | approximation | ꟻLIP renders of every scene, and their PSNR and ꟻLIP."""
    for scene_name, gb, note, cam in plan.scenes:
        ex, rows = render_rows(gb, cam, plan.lights, work.src, work.approxs)
        suffix = "" if scene_name == "sphere" else f"_{scene_name}"
        for name, _im, _e, mm in rows:
            work.mat["methods"][name]["psnr" + suffix] = mm["psnr"]
            work.mat["methods"][name]["flip" + suffix] = mm["flip"]
        p = f"img/{work.slug}-{scene_name}.png"
        figures.plot_renders(ex, rows, work.tmp / p, title=f"{work.src.name} — {note}",
                             label=figures.reference_label(work.src),
                             crop=gb.mask if scene_name == "venus" else None)
        work.mat["images"][scene_name] = p


#: the steps of one material, in order (their labels are :data:`STEPS`)
_STAGES = {"fit": _stage_fit, "metrics": _stage_metrics, "factor maps": _stage_factor_maps,
           "slices": _stage_slices, "sweeps": _stage_sweeps, "renders": _stage_renders}


def _publish(tmp: Path, out: Path):
    """Move the finished report into *out*: whole if *out* is new, else images first
    and ``index.html`` last (each an atomic rename). Permissions follow the umask
    (temporary files are created private)."""
    mask = os.umask(0)
    os.umask(mask)
    for f in [tmp, tmp / "img", *(tmp / "img").iterdir(), tmp / "report.json", tmp / "index.html"]:
        os.chmod(f, (0o777 if f.is_dir() else 0o666) & ~mask)
    if not out.exists():
        os.rename(tmp, out)
        return
    (out / "img").mkdir(exist_ok=True)
    for f in sorted((tmp / "img").iterdir()):
        os.replace(f, out / "img" / f.name)
    os.replace(tmp / "report.json", out / "report.json")
    os.replace(tmp / "index.html", out / "index.html")


# -- HTML -----------------------------------------------------------------------------------------
CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
h3{font-size:1.05em;margin-bottom:.3em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}th{background:#f3f3f3}
td:first-child,th:first-child{text-align:left}
td.best{background:#d8f0d0;font-weight:bold}
td.alpha{text-align:left;white-space:nowrap}
.swatch{display:inline-block;width:1.6em;height:1.1em;border:1px solid #777;vertical-align:middle;margin-right:.4em}
table.prov td{text-align:left}table.prov td:first-child{color:#555;white-space:nowrap}
img{max-width:100%;height:auto;border:1px solid #eee}
.note{color:#555;font-size:.92em}
nav a{margin-right:1em}
"""

HOW_TO_READ = (
    "Each material is fitted by every method at (about) equal storage. <b>Factor maps</b>: "
    "the textures p′, q′ of the homomorphic fit, each divided by its maximum over the hemisphere "
    "(the texels inside the red outline, the only ones directions above the horizon look up; white = 1), "
    "with the hemisphere's outline; α holds the scale (the 2001 paper's results figure), shown as a "
    "colour swatch (α divided by its largest channel) beside its RGB values, also in the table. "
    "<b>Slices</b>: the BRDF's luminance against the outgoing angle θo in the plane of "
    "incidence (the mirror direction at θo = θi, grey line), log scale — the exact "
    "BRDF in black. <b>Sweeps</b>: validation error of the homomorphic fit as the smoothness "
    "λ and the texture resolution change. <b>Renders</b>: the exact BRDF, the approximation "
    "(8-bit textures in each model's storage, as a GPU samples them) and the per-pixel ꟻLIP error (black = none, "
    "white = 1), on a ray-traced sphere and, where a GPU adapter exists, on the Venus mesh "
    f"(rendered at {VENUS_SCALE}× the image size and cropped to the statue). "
    "<b>Table</b>: relative RMS (in full, and trimmed: without the worst 0.1 % of the "
    "pairs, by each pair's own relative RMS), RMS of log f and cosine-weighted RMS (sr⁻¹) of the stored "
    "(8-bit) approximation on the validation set named under each material (fresh random "
    "direction pairs, or held-out measurements for scattered data); PSNR and ꟻLIP over the "
    "sphere's pixels; texture bytes at 8 bits per channel; fit time; α of the homomorphic fits. "
    "The best value of each "
    "column is highlighted (lowest, highest for PSNR).")


#: the error-vs-storage figure inside the report folder
STORAGE_FIGURE = "img/storage.png"
STORAGE_NOTE = ("Held-out log RMSE (fresh random pairs) against the model's exact 8-bit storage, log-log: "
                "<code>best</code> (fit --auto at each budget) against NMF/SVD at the same budgets and the "
                "fixed-size GGX and NPF fits, from <code>brdfactor bench storage</code>. This is the picture to "
                "decide from: the error a few kilobytes buy.")


def read_storage_records(path) -> tuple:
    """``(path, records)`` of a ``brdfactor bench storage -o FILE`` JSON, validated whole:
    each record needs ``source``, ``method`` (str), ``storage_bytes`` (> 0) and ``log_rmse``
    (finite, > 0). InputError / FileFormatError naming the file otherwise."""
    data = read_json_file(path)
    records = data.get("records") if isinstance(data, dict) else None
    if not isinstance(records, list) or not records:
        raise FileFormatError(path, "not a `brdfactor bench storage` result (no \"records\" list)")
    for k, r in enumerate(records):
        ok = isinstance(r, dict) and isinstance(r.get("source"), str) and isinstance(r.get("method"), str)
        try:
            ok = ok and float(r["storage_bytes"]) > 0 and np.isfinite(float(r["log_rmse"])) and float(r["log_rmse"]) > 0
        except (KeyError, TypeError, ValueError):
            ok = False
        if not ok:
            raise FileFormatError(path, f"record {k}: needs source, method, storage_bytes > 0 and a finite "
                                        f"log_rmse > 0, got {r!r:.200}")
    return str(path), records


def _esc(x) -> str:
    return html.escape(str(x), quote=True)


def _fmt(v, fmt):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "—"
    try:
        return fmt.format(int(v) if "d}" in fmt else float(v))
    except (TypeError, ValueError):
        return _esc(v)


#: extra columns shown when the Venus mesh was rendered
VENUS_COLUMNS = (("psnr_venus", "PSNR Venus (dB)", "{:.2f}", "max"), ("flip_venus", "ꟻLIP Venus", "{:.4f}", "min"))
#: the column of scattered sources: the sphere of each method's held-out predictions
#: (:func:`~.evaluate.held_out_image_metrics`; the PSNR column's reference is the interpolant)
HELDOUT_COLUMNS = (("psnr_heldout", "PSNR held out (dB)", "{:.2f}", "max"),)


def metrics_table(methods: dict) -> str:
    """HTML table: a row per method (columns :data:`COLUMNS`, plus :data:`VENUS_COLUMNS`
    when present), the best value of each column in ``class="best"``."""
    columns = list(COLUMNS)
    if any(m.get("psnr_venus") is not None for m in methods.values()):
        at = [k for k, *_r in columns].index("flip") + 1  # after the sphere's image columns
        columns[at:at] = VENUS_COLUMNS
    if any(m.get("psnr_heldout") is not None for m in methods.values()):
        at = [k for k, *_r in columns].index("flip") + 1
        columns[at:at] = HELDOUT_COLUMNS
    best = {}
    for key, _h, _f, better in columns:
        vals = [m.get(key) for m in methods.values()]
        vals = [float(v) for v in vals if v is not None and np.isfinite(float(v))]
        if len(vals) > 1:
            best[key] = max(vals) if better == "max" else min(vals)
    head = "".join(f"<th>{_esc(h)}</th>" for _k, h, _f, _b in columns)
    rows = []
    for name, m in methods.items():
        cells = []
        for key, _h, fmt, _b in columns:
            v = m.get(key)
            hit = key in best and v is not None and np.isfinite(float(v)) and float(v) == best[key]
            cls = ' class="best"' if hit else ""
            cells.append(f"<td{cls}>{_fmt(v, fmt)}</td>")
        cells.append(f'<td class="alpha">{alpha_cell(m.get("alpha"))}</td>')
        rows.append(f'<tr><td title="{_esc(m.get("description", ""))}">{_esc(name)}</td>{"".join(cells)}</tr>')
    return (f'<table class="metrics"><thead><tr><th>method</th>{head}<th>α (RGB)</th></tr></thead>'
            f'<tbody>{"".join(rows)}</tbody></table>')


def alpha_cell(alpha) -> str:
    """HTML of α: a colour swatch (:func:`brdfactor.plot.factors.alpha_swatch`) and its
    values; "—" for a method without α (the separable baselines)."""
    if alpha is None:
        return "—"
    rgb = alpha_swatch(alpha)
    hexc = "#" + "".join(f"{int(round(255 * float(np.clip(c, 0, 1)))):02x}" for c in rgb)
    vals = " / ".join(f"{float(a):.4g}" for a in alpha)
    return (f'<span class="swatch" style="background:{hexc}" title="α = {_esc(vals)}"></span>'
            f"{_esc(vals)}")


def _figure(mat, key, heading, alt):
    p = mat["images"].get(key)
    if not p:
        return ""
    return f'<h3>{_esc(heading)}</h3><img src="{_esc(p)}" alt="{_esc(alt)}">'


def render_html(prov: dict, materials: list, storage: bool = False) -> str:
    """The page (a string): header, provenance, how to read it, the error-vs-storage figure
    (*storage*: it was drawn), a section per material."""
    parts = ['<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>brdfactor report: {_esc(', '.join(m['name'] for m in materials))}</title>",
             f"<style>{CSS}</style></head><body>",
             "<h1>brdfactor results report</h1>",
             '<p class="note">Homomorphic factorization of BRDFs (McCool, Ang &amp; Ahmad, SIGGRAPH 2001) '
             "against separable baselines at equal storage.</p>",
             '<table class="prov">' + "".join(f"<tr><td>{_esc(k)}</td><td>{_esc(v)}</td></tr>"
                                              for k, v in prov.items()) + "</table>",
             f"<h2>How to read this</h2><p>{HOW_TO_READ}</p>"]
    if storage:
        parts.append(f"<h2>Error vs storage</h2><p>{STORAGE_NOTE}</p>"
                     f'<img src="{STORAGE_FIGURE}" alt="log RMSE against bytes, per source">')
    if len(materials) > 1:
        parts.append("<nav>" + "".join(f'<a href="#{_esc(m["slug"])}">{_esc(m["name"])}</a>'
                                       for m in materials) + "</nav>")
    for m in materials:
        parts.append(f'<section id="{_esc(m["slug"])}"><h2>{_esc(m["name"])}</h2>')
        parts.append(f'<p class="note">spec <code>{_esc(m["spec"])}</code>; '
                     f'{"isotropic" if m["isotropic"] else "anisotropic"}; validation on {_esc(m["validation"])}.</p>')
        parts.extend(f'<p class="note">{_esc(n)}</p>' for n in m.get("notes", []))
        parts.append("<h3>Metrics</h3>" + metrics_table(m["methods"]))
        parts.append(_figure(m, "factors", "Factor maps and α (homomorphic fit)", "factor maps"))
        parts.append(_figure(m, "slices", "Slices: exact vs approximations", "BRDF slices"))
        parts.append(_figure(m, "sweeps", "Error vs λ and resolution", "error sweeps"))
        parts.append(_figure(m, "sphere", "Rendered: sphere", "sphere renders"))
        parts.append(_figure(m, "venus", "Rendered: Venus", "Venus renders"))
        parts.append("</section>")
    parts.append("</body></html>\n")
    return "\n".join(parts)
