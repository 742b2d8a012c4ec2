r"""Batch evaluation of whole databases: every (material, method) task, in parallel on Dask.

Inputs (:func:`expand_inputs`)
------------------------------
* a file — its format detected from its content
  (:func:`brdfactor.registry.detect_format`); a CURET ``abrdf.dat`` (or its folder)
  expands to all its samples, ``PATH#N``;
* a folder — every MERL / RGL / Neural-BRDF file inside (recursively, sorted), and
  every CURET database inside; other files (and files that fail to open) are skipped
  with a note;
* a source spec (``ggx-aniso:alpha_x=0.1``, ``PATH#MEMBER``).

A material is named by its file and canonical member: ``abrdf.dat#5``,
``abrdf.dat#leather`` and the 5th sample of ``abrdf.dat`` are one material, key
``curet-05-leather``; naming a material twice (by any spelling) is an error.

Everything is validated before the first task starts and before anything is written:
every option's range, the methods, the image scenes, the output folder (new, empty, or
an earlier batch's), every input (each named file opened and checked whole) and the
Dask scheduler (connected). A failure is a :class:`~brdfactor.errors.BRDFactorError`
(one line on the command line, exit status 2) and creates nothing.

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
import tempfile
import time
import traceback
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from .._io import write_text_atomic
from .._json import to_jsonable
from .._optional import require
from .._progress import progress_bar
from ..errors import BRDFactorError, InputError, unknown_choice
from ..factor.io import save as save_factors
from ..factor.model import FactoredBRDF
from ..formats.curet1999 import SAMPLE_NAMES, CURETDatabase, sample_number
from ..formats.curet1999 import slug as curet_slug
from ..registry import detect_format, open_source
from .evaluate import IMAGES, fit_and_evaluate, image_shape
from .methods import parse_methods
from .tables import summary_markdown

#: formats a folder is searched for (others are skipped with a note)
FOLDER_FORMATS = ("merl", "rgl", "nbrdf", "curet")
#: columns of results.csv (then any other scalar field)
CSV_COLUMNS = ("material", "dataset", "method", "status", "protocol", "rel_rms", "rel_rms_trim", "log_rmse",
               "cos_rmse", "max_rel", "rel_rms_float", "rel_rms_trim_float", "log_rmse_float", "cos_rmse_float",
               "max_rel_float",
               "psnr_sphere", "flip_sphere", "psnr_sphere_heldout", "flip_sphere_heldout", "psnr_venus", "flip_venus", "storage_bytes", "texels",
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


def curet_key(number: int) -> str:
    """The key of CURET sample *number*: ``curet-05-leather`` (number, then canonical name)."""
    name = SAMPLE_NAMES.get(int(number))
    return f"curet-{int(number):02d}" + (f"-{safe_key(curet_slug(name))}" if name else "")


@dataclass
class _Found:
    """What the inputs hold so far: materials, notes, and each material's identity (the file
    and canonical member it resolves to) -> the input that named it."""

    mats: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    seen: dict = field(default_factory=dict)

    def add(self, identity, material: Material, origin: tuple, *, quiet_repeat: bool = False):
        """Add *material* unless its *identity* was seen. *origin* is ``(index, text)`` of
        the input that names it: a repeat from another input is an error (the same material
        twice); *quiet_repeat* skips one from the same input (a folder's CURET files)."""
        if identity in self.seen:
            first = self.seen[identity]
            if quiet_repeat and first == origin:
                return
            raise InputError(f"duplicate input: {origin[1]!r} is the same material as {first[1]!r} "
                             f"({material.spec}); give each material once")
        self.seen[identity] = origin
        self.mats.append(material)


def expand_inputs(inputs) -> tuple:
    """INPUTS -> ``(materials, notes)`` (see the module docstring), every material validated.

    A file or spec named in *inputs* is opened (the whole file validated) and any problem
    raises a :class:`~brdfactor.errors.BRDFactorError`; files found inside a folder that
    cannot be opened are skipped with a note. ``PATH#MEMBER`` is resolved to its canonical
    member (``abrdf.dat#leather`` is ``abrdf.dat#5``, key ``curet-05-leather``); a material
    named twice, by any spelling, is an error.

    Returns
    -------
    materials : list of Material
        Unique keys (a clash of different materials gets ``-2``, ``-3``, ... appended).
    notes : list of str
        Skipped files and why.
    """
    found = _Found()
    for index, item in enumerate(inputs):
        text = os.fspath(item)
        origin = (index, text)
        if not text.strip():
            raise InputError("batch: an empty INPUT (give files, folders or source specs)")
        p = Path(text)
        try:
            is_dir, is_file = p.is_dir(), p.is_file()
        except OSError as exc:  # e.g. a name too long for the file system
            raise InputError(f"INPUT {text[:60]!r}{'...' if len(text) > 60 else ''}: "
                             f"not a usable path or spec ({exc.strerror})") from None
        if is_dir:
            _add_folder(found, p, origin)
        elif is_file:
            _add_file(found, p, origin, explicit=True)
        else:
            _add_spec(found, text, origin)
    return _unique_keys(found.mats), found.notes


def _add_folder(found: _Found, p: Path, origin: tuple):
    """A folder: itself when its format is detected (a CURET database), else every data
    file inside (recursively, sorted; documentation files skipped with a note)."""
    try:
        fmt = detect_format(p)
    except BRDFactorError:
        fmt = None
    if fmt is not None:
        _add_file(found, p, origin, explicit=True)
        return
    files = sorted(q for q in p.rglob("*") if q.is_file() and not q.name.startswith("."))
    before = len(found.mats)
    for q in files:
        if q.suffix.lower() in (".md", ".txt", ".json", ".csv") and q.name != "table.txt":
            found.notes.append(f"skipped {q}: documentation/metadata file")
            continue
        _add_file(found, q, origin, explicit=False)
    if len(found.mats) == before:
        found.notes.append(f"{p}: no MERL / RGL / Neural-BRDF / CURET file found")


def _add_file(found: _Found, p: Path, origin: tuple, explicit: bool):
    """One file (or CURET folder), opened to validate it; *explicit* when named on the
    command line (then any problem is an error), else found in a folder (then a note)."""
    try:
        fmt = detect_format(p)
        if fmt.name == "curet":
            entries = _curet_entries(p)
        elif not explicit and fmt.name not in FOLDER_FORMATS:
            found.notes.append(f"skipped {p}: format {fmt.name} is not one a folder is searched for "
                               f"({', '.join(FOLDER_FORMATS)})")
            return
        else:
            _validate(str(p))
            entries = [(("file", p.resolve()), Material(safe_key(p.stem), str(p), fmt.name))]
    except BRDFactorError as exc:
        if explicit:
            raise
        found.notes.append(f"skipped {p}: {exc}")
        return
    for identity, mat in entries:  # a folder holds table.txt and abrdf.dat: one database, once
        found.add(identity, mat, origin, quiet_repeat=not explicit or fmt.name == "curet")


def _curet_base(db: CURETDatabase, path: Path) -> Path:
    data = db.folder / "abrdf.dat"
    return data if data.is_file() else path


def _curet_entries(p: Path) -> list:
    """``(identity, Material)`` of every sample of the CURET database at *p* (parsed and
    validated whole)."""
    db = CURETDatabase(p)
    base = _curet_base(db, p)
    return [(("curet", db.folder.resolve(), n), Material(curet_key(n), f"{base}#{n}", "curet"))
            for n in sorted(db.values)]


def _add_spec(found: _Found, text: str, origin: tuple):
    """A source spec that is no file: ``PATH#MEMBER`` (resolved to the canonical member) or
    an analytic model / preset (``ggx:alpha=0.1``), opened to validate it."""
    identity, mat = resolve_spec(text)
    if identity[0] != "curet":  # a CURET database was parsed whole by resolve_spec
        _validate(text)
    found.add(identity, mat, origin)


def resolve_spec(text: str) -> tuple:
    """``(identity, Material)`` of a spec: ``PATH#MEMBER`` resolved to its canonical member
    (``abrdf.dat#leather`` and ``abrdf.dat#5`` have one identity and the key
    ``curet-05-leather``), a file by its resolved path, else the spec's text (a model).
    Raises the reader's error for an unknown member; other specs are not opened here."""
    head, _, member = text.rpartition("#")
    path = Path(head) if head else None
    if Path(text).exists() or path is None or not member or not path.exists():
        if Path(text).exists():
            p = Path(text)
            return ("file", p.resolve()), Material(safe_key(p.stem), text, detect_format(p).name)
        return ("spec", text.strip()), Material(safe_key(text.replace("/", "_")), text, "analytic")
    fmt = detect_format(path)
    if fmt.name == "curet":
        db = CURETDatabase(path)
        n = sample_number(member, db.values)
        return ("curet", db.folder.resolve(), n), Material(curet_key(n), f"{_curet_base(db, path)}#{n}", "curet")
    names = fmt.members(path) if fmt.members is not None else []
    canon = next((m for m in names if m.lower() == member.strip().lower()), member.strip())
    return ("member", path.resolve(), canon), Material(safe_key(f"{path.stem}-{canon}"), f"{path}#{canon}",
                                                       fmt.name)


def _validate(spec: str):
    """Open *spec* once, validating it (readers check the whole file); raises its error."""
    open_source(spec)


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
                                      validation=options.get("validation", VALIDATION_PAIRS),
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


#: default of ``validation`` in batch and report: fresh random direction pairs on which the
#: stored (8-bit) model is compared with an analytic or dense source (scattered sources are
#: compared on K-fold held-out measurements instead); the fit's own default too
VALIDATION_PAIRS = 100_000
#: most fit samples or validation pairs an option may ask for (memory stays bounded)
MAX_PAIRS = 10_000_000
#: range of the image side (pixels)
IMAGE_SIDE = (16, 4096)
#: range of the number of folds of the held-out evaluation of scattered data
FOLDS = (2, 50)
#: a Dask scheduler address: [protocol://]host:port (host a name, IPv4 or [IPv6])
_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9._-]*)"
                      r":(\d{1,5})$")
#: seconds to wait for a scheduler given by --scheduler
CONNECT_TIMEOUT_S = 10


def check_int(value, option: str, low: int, high: int, what: str = "") -> int:
    """*value* (an int or its text) as an int within *low*..*high*, else an InputError
    naming *option* (and *what* it counts)."""
    if isinstance(value, bool):
        value = str(value)
    try:
        v = value if isinstance(value, int) else int(str(value).strip().replace("_", ""))
    except ValueError:
        raise InputError(f"{option} {value!r}: expected a whole number{f' ({what})' if what else ''}") from None
    if not low <= v <= high:
        def num(x):
            return f"{x:,}" if abs(x) >= 10_000 else str(x)
        raise InputError(f"{option} {v}: must be within {num(low)}..{num(high)}{f' ({what})' if what else ''}")
    return v


def max_workers() -> int:
    """The most LocalCluster workers a batch may start: 4 per CPU."""
    return 4 * max(1, os.cpu_count() or 1)


def check_scheduler(address) -> str | None:
    """A syntactically valid Dask scheduler address (or None), else an InputError."""
    if address is None:
        return None
    text = str(address).strip()
    m = _ADDRESS.match(text)
    if not m or not 1 <= int(m.group(1)) <= 65535:
        raise InputError(f"--scheduler {address!r}: expected a Dask scheduler address "
                         "[tcp://]HOST:PORT, e.g. tcp://127.0.0.1:8786")
    return text


def check_output_folder(out, marker: str, what: str) -> Path:
    """Check that *out* can be written before anything is: an existing folder must be empty
    or hold *marker* (a previous *what*); a new one must be creatable (probed with a
    temporary folder in its nearest existing parent, removed at once). -> ``Path(out)``."""
    if not str(out).strip():
        raise InputError("-o/--out: an empty output folder name")
    out = Path(out)
    try:
        if out.exists():
            if not out.is_dir():
                raise InputError(f"{out}: exists and is not a folder (give a new or existing folder)")
            if any(out.iterdir()) and not (out / marker).exists():
                raise InputError(f"{out}: a non-empty folder that holds no {what} ({marker}); "
                                 "give a new or empty folder")
            probe_in = out
        else:
            probe_in = next((q for q in out.absolute().parents if q.exists()), Path("/"))
            if not probe_in.is_dir():
                raise InputError(f"{out}: cannot be created, {probe_in} is not a folder")
        tempfile.TemporaryDirectory(prefix=".brdfactor-probe-", dir=probe_in).cleanup()
    except OSError as exc:
        raise InputError(f"{out}: cannot write there ({exc.strerror or exc})") from None
    return out


@dataclass(frozen=True)
class BatchOptions:
    """How :func:`run_batch` runs (its keyword arguments).

    Attributes
    ----------
    methods : str or sequence
        Method names (:data:`brdfactor.evaluation.methods.METHODS`).
    workers : int
        LocalCluster worker processes (one thread each), 0..:func:`max_workers`; 0 runs
        in-process.
    scheduler : str, optional
        Address of an existing Dask scheduler (then *workers* is ignored).
    images, validation, image_size, k, seed, samples
        Passed to :func:`~brdfactor.evaluation.evaluate.fit_and_evaluate`; *image_size*
        is a side or ``(width, height)``.
    progress : bool
        A tqdm bar over the tasks.
    """

    methods: object = ("paper", "best")
    workers: int = 2
    scheduler: str | None = None
    images: tuple = ("sphere",)
    validation: int = VALIDATION_PAIRS
    image_size: object = 256
    k: int = 5
    seed: int = 0
    samples: int | None = None
    progress: bool = True

    def checked(self) -> "BatchOptions":
        """These options validated (every range, the scene names, the scheduler address);
        raises an InputError naming the command-line option. -> a normalised copy."""
        w, h = image_shape(self.image_size)
        for side in (w, h):
            check_int(side, "--size", *IMAGE_SIDE, "image width and height in pixels")
        images = tuple(dict.fromkeys(str(i).strip() for i in self.images))
        for im in images:
            if im not in IMAGES:
                raise unknown_choice("image scene", im, IMAGES)
        return replace(
            self, images=images, image_size=w if w == h else (w, h), scheduler=check_scheduler(self.scheduler),
            workers=check_int(self.workers, "--workers", 0, max_workers(), "LocalCluster processes; 0: in-process"),
            validation=check_int(self.validation, "--validation", 1, MAX_PAIRS, "fresh validation pairs"),
            k=check_int(self.k, "--folds", *FOLDS, "folds of the held-out evaluation of scattered data"),
            seed=check_int(self.seed, "--seed", 0, 2 ** 63 - 1),
            samples=None if self.samples is None else check_int(self.samples, "--samples", 1, MAX_PAIRS,
                                                                 "fit pairs of the homomorphic methods"))

    def task_options(self) -> dict:
        """The ``options`` of :func:`run_task` (also recorded in each result)."""
        size = self.image_size
        return {"seed": int(self.seed), "validation": int(self.validation), "images": list(self.images),
                "image_size": int(size) if np.ndim(size) == 0 else [int(x) for x in size], "k": int(self.k),
                "samples": self.samples}


def _client(workers: int, scheduler):
    """A Dask client: of the scheduler at *scheduler* (connection failures are an InputError)
    or of a new LocalCluster of *workers* processes. -> ``(client, cluster or None)``."""
    require("distributed", "batch runs on Dask (pip install 'brdfactor[batch]')")
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else 'no answer'})") from None
    cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                           dashboard_address=":0", env=dict(_THREAD_ENV))
    return Client(cluster), cluster


def run_batch(inputs, outdir, options: BatchOptions | None = None, *, log=print, **kwargs) -> BatchReport:
    """Evaluate every method on every material of *inputs*; write OUTDIR (module doc).

    Everything is checked before anything is written: the options, the methods, the
    output folder, every input (each file opened and validated, ``PATH#MEMBER`` resolved)
    and the Dask scheduler (connected); a failure raises a
    :class:`~brdfactor.errors.BRDFactorError` and creates nothing.

    Parameters
    ----------
    inputs : list of str / PathLike
        Files, folders, CURET databases, source specs.
    outdir : PathLike
        A new folder, an empty one, or that of an earlier batch (resumed).
    options : BatchOptions, optional
        Methods, workers, evaluation settings; its fields may also be given as keyword
        arguments (``methods=``, ``workers=``, ``scheduler=``, ``images=``,
        ``validation=``, ``image_size=``, ``k=``, ``seed=``, ``samples=``,
        ``progress=``), which override those of *options*.
    log : callable(str)
        Where notes and the summary line go.
    """
    opts = (replace(options, **kwargs) if options is not None else BatchOptions(**kwargs)).checked()
    t0 = time.perf_counter()
    meths = [m.name for m in parse_methods(opts.methods)]
    out = check_output_folder(outdir, "materials.json", "brdfactor batch")
    mats, notes = _materials(inputs, log)
    todo = [(m, meth) for m in mats for meth in meths if not is_done(out, m.key, meth)]
    skipped = len(mats) * len(meths) - len(todo)
    dask = bool(todo) and (int(opts.workers) > 0 or bool(opts.scheduler))
    client, cluster = _client(opts.workers, opts.scheduler) if dask else (None, None)
    try:
        (out / "results").mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / "materials.json", json.dumps([asdict(m) for m in mats], indent=1) + "\n")
        log(f"batch: {len(mats)} materials × {len(meths)} methods = {len(mats) * len(meths)} tasks; "
            f"{skipped} already done, {len(todo)} to run")
        results = _run_tasks(todo, out, opts, log, client)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    files = collect(out, mats, meths)
    failures = [r for r in results if r["status"] == "error"]
    rep = BatchReport(materials=len(mats), tasks=len(mats) * len(meths),
                      ran=sum(r["status"] == "ok" for r in results), skipped=skipped, failed=len(failures),
                      notes=notes, failures=failures, files={k: str(v) for k, v in files.items()},
                      elapsed_s=time.perf_counter() - t0)
    log(f"batch: ran {rep.ran}, skipped {rep.skipped} (done before), failed {rep.failed}; "
        f"wrote {files['summary']}")
    return rep


def _materials(inputs, log) -> tuple:
    """The materials of *inputs* (each validated) and the notes (logged); raises when there is none."""
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    if not inputs:
        raise InputError("batch: no INPUT given (files, folders, CURET databases or source specs)")
    mats, notes = expand_inputs(inputs)
    for n in notes:
        log(f"note: {n}")
    if not mats:
        raise InputError("batch: the inputs hold no material (see the notes above)")
    return mats, notes


def _run_tasks(todo: list, out: Path, opts: BatchOptions, log, client=None) -> list:
    """Run the (material, method) tasks *todo*, in this process or on the Dask *client*,
    with a progress bar; failures are reported as they come. -> the tasks' return values."""
    results = []
    with progress_bar(opts.progress and bool(todo), total=len(todo), desc="batch", unit="task",
                      leave=True) as bar:
        def done(r):
            results.append(r)
            bar.update(1)
            if r["status"] == "error":
                msg = f"failed: {r['material']} / {r['method']}: {r.get('error_type')}: {r.get('error')}"
                (bar.write if bar else log)(msg)

        if todo and client is None:
            local = {**opts.task_options(), "limit_threads": False}
            for m, meth in todo:
                done(run_task(asdict(m), meth, str(out.resolve()), local))
        elif todo:
            _run_on_dask(todo, out, opts, done, client)
    return results


def _run_on_dask(todo: list, out: Path, opts: BatchOptions, done, client):
    """Submit every task to the Dask *client*; hand each result to *done* as it completes
    (a task whose worker died is recorded like a failed task)."""
    from distributed import as_completed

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
