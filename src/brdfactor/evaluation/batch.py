r"""Batch evaluation of whole databases: every (material, method) task, in parallel on Dask.

Inputs (:func:`expand_inputs`)
------------------------------
* a file — its format detected from its content
  (:func:`brdfactor.registry.detect_format`); a CURET ``abrdf.dat`` (or its folder)
  expands to all its samples, ``PATH#N``;
* a folder — every MERL / RGL / Neural-BRDF file inside (recursively, sorted), and
  every CURET database inside; other files are skipped with a note;
* a source spec (``ggx-aniso:alpha_x=0.1``, ``PATH#MEMBER``).

An explicitly named file whose format cannot be detected is kept as a material: its
tasks fail (with the reader's message) like any other failure.

Tasks and outputs
-----------------
Each task runs :func:`brdfactor.evaluation.evaluate.fit_and_evaluate` (cross-validated
for scattered sources) and writes, atomically, in this order::

    OUTDIR/results/<material>/<method>.bfac | .npz    the fitted model
    OUTDIR/results/<material>/<method>.json           the result (written last)

so a ``.json`` marks a finished task: a re-run skips it (**resumable**). A failing
task writes ``<method>.error.json`` (error type, message, traceback) and the others
go on; a failed task is retried on the next run. At the end
:func:`collect` gathers every result into ``OUTDIR/results.json``, ``results.csv``
and ``summary.md`` (:mod:`.tables`).

Parallelism: ``dask.distributed`` — a ``LocalCluster`` of *workers* processes with
one thread each (BLAS limited to one thread per worker), or ``Client(scheduler)``
for an existing cluster (every worker must see the input files and OUTDIR, e.g. a
shared file system). ``workers=0`` runs the tasks in this process, without Dask.
"""
from __future__ import annotations

import csv
import io
import json
import os
import re
import time
import traceback
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from threadpoolctl import threadpool_limits

from .._io import write_text_atomic
from .._json import to_jsonable
from .._optional import require
from .._progress import progress_bar
from ..errors import BRDFactorError, InputError, unknown_choice
from ..factor.io import save as save_factors
from ..factor.model import FactoredBRDF
from ..formats.curet1999 import CURETDatabase
from ..registry import detect_format, open_source
from .evaluate import IMAGES, fit_and_evaluate
from .methods import parse_methods
from .tables import summary_markdown

#: formats a folder is searched for (others are skipped with a note)
FOLDER_FORMATS = ("merl", "rgl", "nbrdf", "curet")
#: columns of results.csv (then any other scalar field)
CSV_COLUMNS = ("material", "dataset", "method", "status", "protocol", "rel_rms", "log_rmse", "cos_rmse",
               "max_rel", "rel_rms_float", "log_rmse_float", "cos_rmse_float", "max_rel_float",
               "psnr_sphere", "flip_sphere", "psnr_venus", "flip_venus", "storage_bytes", "texels",
               "fit_time_s", "task_time_s", "spec", "error")
_THREAD_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")}


@dataclass(frozen=True)
class Material:
    """One material of a batch: ``spec`` opens it, ``key`` names its results folder."""

    key: str
    spec: str
    dataset: str


def safe_key(text: str) -> str:
    """A file-system-safe folder name for a material."""
    k = re.sub(r"[^A-Za-z0-9._+=-]+", "_", text).strip("._")
    return k or "material"


def _curet_materials(path: Path) -> list:
    db = CURETDatabase(path)
    data = db.folder / "abrdf.dat"
    base = data if data.is_file() else path
    return [Material(f"curet-{n:02d}", f"{base}#{n}", "curet") for n in sorted(db.values)]


@dataclass
class _Found:
    """What the inputs hold so far: materials, notes, and the CURET folders already seen."""

    mats: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    curet: set = field(default_factory=set)


def expand_inputs(inputs) -> tuple:
    """INPUTS -> ``(materials, notes)`` (see the module docstring).

    Returns
    -------
    materials : list of Material
        Unique keys (a clash gets ``-2``, ``-3``, ... appended).
    notes : list of str
        Skipped files and why.
    """
    found = _Found()
    for item in inputs:
        text = os.fspath(item)
        p = Path(text)
        if p.is_dir():
            _add_folder(found, p)
        elif p.is_file():
            _add_file(found, p, True)
        else:
            found.mats.append(_spec_material(text))
    return _unique_keys(found.mats), found.notes


def _add_folder(found: _Found, p: Path):
    """A folder: itself when its format is detected (a CURET database), else every data
    file inside (recursively, sorted; documentation files skipped with a note)."""
    try:
        fmt = detect_format(p)
    except BRDFactorError:
        fmt = None
    if fmt is not None:
        _add_file(found, p, True)
        return
    files = sorted(q for q in p.rglob("*") if q.is_file() and not q.name.startswith("."))
    before = len(found.mats)
    for q in files:
        if q.suffix.lower() in (".md", ".txt", ".json", ".csv") and q.name != "table.txt":
            found.notes.append(f"skipped {q}: documentation/metadata file")
            continue
        _add_file(found, q, False)
    if len(found.mats) == before:
        found.notes.append(f"{p}: no MERL / RGL / Neural-BRDF / CURET file found")


def _add_file(found: _Found, p: Path, explicit: bool):
    """One file (or CURET folder); *explicit* when named on the command line (then kept
    even if unreadable: its tasks fail with the reader's message), else found in a folder."""
    try:
        fmt = detect_format(p)
    except BRDFactorError as exc:
        if explicit:
            found.mats.append(Material(safe_key(p.stem), str(p), "unknown"))
        else:
            found.notes.append(f"skipped {p}: {exc}")
        return
    if fmt.name == "curet":
        _add_curet(found, p, explicit)
        return
    if not explicit and fmt.name not in FOLDER_FORMATS:
        found.notes.append(f"skipped {p}: format {fmt.name} is not one a folder is searched for "
                           f"({', '.join(FOLDER_FORMATS)})")
        return
    found.mats.append(Material(safe_key(p.stem), str(p), fmt.name))


def _add_curet(found: _Found, p: Path, explicit: bool):
    """Every sample of the CURET database at *p* (once per database folder)."""
    folder = (p if p.is_dir() else p.parent).resolve()
    if folder in found.curet:
        return
    found.curet.add(folder)
    try:
        found.mats.extend(_curet_materials(p))
    except BRDFactorError as exc:
        if explicit:  # its tasks fail with the reader's message
            found.mats.append(Material("curet-" + safe_key(folder.name), str(p), "curet"))
        else:
            found.notes.append(f"skipped {p}: {exc}")


def _spec_material(text: str) -> Material:
    """A source spec that is no file (``ggx:alpha=0.1``, ``PATH#MEMBER``)."""
    dataset = "curet" if "#" in text and "curet" in text.lower() else (
        "measured" if "#" in text else "analytic")
    return Material(safe_key(text.replace("/", "_")), text, dataset)


def _unique_keys(mats) -> list:
    """*mats* with clashing keys made unique (``-2``, ``-3``, ... appended)."""
    out, keys = [], {}
    for m in mats:
        n = keys.get(m.key, 0) + 1
        keys[m.key] = n
        out.append(m if n == 1 else Material(f"{m.key}-{n}", m.spec, m.dataset))
    return out


# ----------------------------------------------------------------------------- one task
def task_paths(outdir, material_key: str, method: str) -> dict:
    d = Path(outdir) / "results" / material_key
    return {"dir": d, "json": d / f"{method}.json", "error": d / f"{method}.error.json"}


def is_done(outdir, material_key: str, method: str) -> bool:
    return task_paths(outdir, material_key, method)["json"].is_file()


def _limit_threads():
    os.environ.update(_THREAD_ENV)
    threadpool_limits(1)  # numpy's BLAS reads the variables at load; limit a loaded one too


def run_task(material: dict, method: str, outdir: str, options: dict) -> dict:
    """Fit and evaluate one (material, method) pair; write its outputs (module doc).

    Runs on a Dask worker (or in-process); never raises for a failing material:
    returns ``{"status": "ok" | "error" | "skipped", ...}``.
    """
    if options.get("limit_threads", True):
        _limit_threads()
    mat = Material(**material)
    paths = task_paths(outdir, mat.key, method)
    base = {"material": mat.key, "spec": mat.spec, "dataset": mat.dataset, "method": method}
    if paths["json"].is_file():
        return {**base, "status": "skipped"}
    t0 = time.perf_counter()
    try:
        res, model = fit_and_evaluate(open_source(mat.spec), method, seed=options.get("seed", 0),
                                      validation=options.get("validation", 100_000),
                                      images=tuple(options.get("images", ("sphere",))),
                                      image_size=options.get("image_size", 256), k=options.get("k", 5),
                                      samples=options.get("samples"))
        paths["dir"].mkdir(parents=True, exist_ok=True)
        model_path = _save_model(model, paths["dir"], method)
        rec = {**base, "status": "ok", **res, "model_file": model_path.name,
               "model_meta": model.meta, "task_time_s": time.perf_counter() - t0, "options": options}
        rec["method"] = method
        write_text_atomic(paths["json"], json.dumps(to_jsonable(rec), indent=1) + "\n")
        if paths["error"].is_file():
            paths["error"].unlink()
        return {**base, "status": "ok", "task_time_s": rec["task_time_s"]}
    except Exception as exc:  # a failed task is recorded and the batch goes on
        rec = {**base, "status": "error", "error_type": type(exc).__name__, "error": str(exc),
               "traceback": traceback.format_exc(), "task_time_s": time.perf_counter() - t0}
        paths["dir"].mkdir(parents=True, exist_ok=True)
        write_text_atomic(paths["error"], json.dumps(rec, indent=1) + "\n")
        return {k: rec[k] for k in (*base, "status", "error_type", "error", "task_time_s")}


def _save_model(model, folder: Path, method: str) -> Path:
    """Write the fitted *model*: a factor file (``.bfac``) or a separable model (``.npz``)."""
    if isinstance(model, FactoredBRDF):
        path = folder / f"{method}.bfac"
        save_factors(model, path)
    else:
        path = folder / f"{method}.npz"
        model.save(path)
    return path


# ----------------------------------------------------------------------------- the batch
@dataclass
class BatchReport:
    """What :func:`run_batch` did: counts, notes and the written files."""

    materials: int
    tasks: int
    ran: int
    skipped: int
    failed: int
    notes: list
    failures: list
    files: dict
    elapsed_s: float

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class BatchOptions:
    """How :func:`run_batch` runs (its keyword arguments).

    Attributes
    ----------
    methods : str or sequence
        Method names (:data:`brdfactor.evaluation.methods.METHODS`).
    workers : int
        LocalCluster worker processes (one thread each); 0 runs in-process.
    scheduler : str, optional
        Address of an existing Dask scheduler (then *workers* is ignored).
    images, validation, image_size, k, seed, samples
        Passed to :func:`~brdfactor.evaluation.evaluate.fit_and_evaluate`.
    progress : bool
        A tqdm bar over the tasks.
    """

    methods: object = ("paper", "best")
    workers: int = 2
    scheduler: str | None = None
    images: tuple = ("sphere",)
    validation: int = 100_000
    image_size: int = 256
    k: int = 5
    seed: int = 0
    samples: int | None = None
    progress: bool = True

    def task_options(self) -> dict:
        """The ``options`` of :func:`run_task` (also recorded in each result)."""
        return {"seed": int(self.seed), "validation": int(self.validation), "images": list(self.images),
                "image_size": int(self.image_size), "k": int(self.k), "samples": self.samples}


def _client(workers: int, scheduler):
    require("distributed", "batch runs on Dask (pip install 'brdfactor[batch]')")
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                           dashboard_address=":0", env=dict(_THREAD_ENV))
    return Client(cluster), cluster


def run_batch(inputs, outdir, options: BatchOptions | None = None, *, log=print, **kwargs) -> BatchReport:
    """Evaluate every method on every material of *inputs*; write OUTDIR (module doc).

    Parameters
    ----------
    inputs : list of str / PathLike
        Files, folders, CURET databases, source specs.
    outdir : PathLike
    options : BatchOptions, optional
        Methods, workers, evaluation settings; its fields may also be given as keyword
        arguments (``methods=``, ``workers=``, ``scheduler=``, ``images=``,
        ``validation=``, ``image_size=``, ``k=``, ``seed=``, ``samples=``,
        ``progress=``), which override those of *options*.
    log : callable(str)
        Where notes and the summary line go.
    """
    opts = replace(options, **kwargs) if options is not None else BatchOptions(**kwargs)
    t0 = time.perf_counter()
    meths = _check(inputs, opts)
    mats, notes = _materials(inputs, log)
    out = Path(outdir)
    (out / "results").mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "materials.json", json.dumps([asdict(m) for m in mats], indent=1) + "\n")
    todo = [(m, meth) for m in mats for meth in meths if not is_done(out, m.key, meth)]
    skipped = len(mats) * len(meths) - len(todo)
    log(f"batch: {len(mats)} materials × {len(meths)} methods = {len(mats) * len(meths)} tasks; "
        f"{skipped} already done, {len(todo)} to run")
    results = _run_tasks(todo, out, opts, log)
    files = collect(out, mats, meths)
    failures = [r for r in results if r["status"] == "error"]
    rep = BatchReport(materials=len(mats), tasks=len(mats) * len(meths),
                      ran=sum(r["status"] == "ok" for r in results), skipped=skipped, failed=len(failures),
                      notes=notes, failures=failures, files={k: str(v) for k, v in files.items()},
                      elapsed_s=time.perf_counter() - t0)
    log(f"batch: ran {rep.ran}, skipped {rep.skipped} (done before), failed {rep.failed}; "
        f"wrote {files['summary']}")
    return rep


def _check(inputs, opts: BatchOptions) -> list:
    """Validate the methods, image scenes and inputs; -> the method names."""
    meths = [m.name for m in parse_methods(opts.methods)]
    for im in opts.images:
        if im not in IMAGES:
            raise unknown_choice("image", im, IMAGES)
    if not inputs:
        raise InputError("batch: no INPUTS given")
    return meths


def _materials(inputs, log) -> tuple:
    """The materials of *inputs* and the notes (logged); raises when there is none."""
    mats, notes = expand_inputs(inputs)
    for n in notes:
        log(f"note: {n}")
    if not mats:
        raise InputError("batch: the inputs hold no material (see the notes above)")
    return mats, notes


def _run_tasks(todo: list, out: Path, opts: BatchOptions, log) -> list:
    """Run the (material, method) tasks *todo*, in this process or on Dask, with a
    progress bar; failures are reported as they come. -> the tasks' return values."""
    results = []
    with progress_bar(opts.progress and bool(todo), total=len(todo), desc="batch", unit="task",
                      leave=True) as bar:
        def done(r):
            results.append(r)
            bar.update(1)
            if r["status"] == "error":
                msg = f"failed: {r['material']} / {r['method']}: {r.get('error_type')}: {r.get('error')}"
                (bar.write if bar else log)(msg)

        if todo and int(opts.workers) == 0 and not opts.scheduler:
            local = {**opts.task_options(), "limit_threads": False}
            for m, meth in todo:
                done(run_task(asdict(m), meth, str(out.resolve()), local))
        elif todo:
            _run_on_dask(todo, out, opts, done)
    return results


def _run_on_dask(todo: list, out: Path, opts: BatchOptions, done):
    """Submit every task to a Dask cluster; hand each result to *done* as it completes
    (a task whose worker died is recorded like a failed task)."""
    from distributed import as_completed

    client, cluster = _client(opts.workers, opts.scheduler)
    try:
        futs = [client.submit(run_task, asdict(m), meth, str(out.resolve()), opts.task_options(), pure=False,
                              key=f"brdfactor-{m.key}-{meth}-{time.time_ns()}") for m, meth in todo]
        for fut in as_completed(futs):
            try:
                done(fut.result())
            except Exception as exc:  # a worker died: record it like a failed task
                m, meth = todo[futs.index(fut)]
                rec = {"material": m.key, "spec": m.spec, "dataset": m.dataset, "method": meth,
                       "status": "error", "error_type": type(exc).__name__, "error": str(exc)}
                write_text_atomic(task_paths(out, m.key, meth)["error"], json.dumps(rec, indent=1) + "\n")
                done(rec)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ----------------------------------------------------------------------------- collect
def load_records(outdir, materials=None, methods=None) -> list:
    """Every result (``<method>.json``) and failure (``<method>.error.json``) under
    OUTDIR/results, as dicts (only the given materials / methods when given)."""
    root = Path(outdir) / "results"
    keys = None if materials is None else {m.key if isinstance(m, Material) else m for m in materials}
    recs = []
    for d in sorted(p for p in root.iterdir() if p.is_dir()) if root.is_dir() else []:
        if keys is not None and d.name not in keys:
            continue
        for f in sorted(d.glob("*.json")):
            is_err = f.name.endswith(".error.json")
            meth = f.name[:-len(".error.json")] if is_err else f.stem
            if methods is not None and meth not in methods:
                continue
            if is_err and (d / f"{meth}.json").is_file():
                continue  # a later run succeeded
            try:
                recs.append(json.loads(f.read_text()))
            except (OSError, json.JSONDecodeError) as exc:
                recs.append({"material": d.name, "method": meth, "status": "error",
                             "error": f"unreadable result {f}: {exc}"})
    return recs


def flat_record(r: dict) -> dict:
    """The scalar fields of a record (CSV row / table input)."""
    return {k: v for k, v in r.items() if isinstance(v, (str, int, float, bool)) or v is None}


def to_csv(records) -> str:
    rows = [flat_record(r) for r in records]
    extra = sorted({k for r in rows for k in r} - set(CSV_COLUMNS) - {"traceback"})
    cols = list(CSV_COLUMNS) + extra
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k, "") for k in cols})
    return buf.getvalue()


def collect(outdir, materials=None, methods=None) -> dict:
    """Write OUTDIR/results.json, results.csv and summary.md from the task files."""
    out = Path(outdir)
    recs = load_records(out, materials, methods)
    slim = [{k: v for k, v in r.items() if k not in ("model_meta", "traceback")} for r in recs]
    files = {"json": out / "results.json", "csv": out / "results.csv", "summary": out / "summary.md"}
    write_text_atomic(files["json"], json.dumps(to_jsonable(slim), indent=1) + "\n")
    write_text_atomic(files["csv"], to_csv(slim))
    write_text_atomic(files["summary"], summary_markdown(slim, methods=methods))
    return files
