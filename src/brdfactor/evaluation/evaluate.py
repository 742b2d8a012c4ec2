r"""Evaluation of a fitted approximation against its source: BRDF-space and image-space errors.

BRDF space (:func:`brdfactor.factor.metrics.errors`, with :math:`\hat f` the
approximation as **stored**, textures at 8 bits in the model's own 8-bit encoding —
``eval(..., quantize=approx.storage_8bit)``: ``log8`` for factored models, ``srgb8``
(snorm8 when signed) for separable ones; :func:`stored_8bit`. The float figures are
reported beside them):

``rel_rms``   :math:`\sqrt{\overline{((\hat f - f)/f)^2}}`;
``rel_rms_trim``  the same without the worst 0.1 % of the pairs (by each pair's own relative
              RMS; :data:`brdfactor.factor.metrics.TRIM_FRACTION`), ≤ ``rel_rms``;
``log_rmse``  :math:`\sqrt{\overline{(\log\max(\hat f, 10^{-3}f) - \log f)^2}}` — the
              prediction is clamped below at :data:`LOG_FLOOR_REL`·f, so a value ≤ 0
              (signed SVD terms, NMF zeros) counts as a factor-1000 error instead of
              an arbitrary :math:`\log 10^{-300}`;
``cos_rmse``  cosine-weighted RMSE (sr⁻¹);
``max_rel``   maximum relative error;

over a validation set:

* analytic and dense measured sources (MERL, RGL, Neural-BRDF): ``validation`` fresh
  pairs uniform in solid angle (seed ``[seed, 0xE7A1]``, independent of the fit's);
* scattered measured sources (fewer than ``factor.fit.SCATTERED_MAX`` measurements,
  e.g. CURET, 205): the measurements themselves — by :func:`evaluate` these are the
  *fit* data (kind ``"measurements (not held out)"``); honest held-out figures come
  from :func:`cross_validated_evaluate`, which fits on K−1 folds and predicts the K-th.

Image space: PSNR (display, dB) and ꟻLIP (LDR, mean) over the covered pixels
(:func:`brdfactor.render.metrics.compare`) of

* ``sphere``: an exact ray-traced sphere G-buffer (CPU,
  :func:`~brdfactor.render.reference.raytrace_sphere_gbuffer`);
* ``venus``: the Venus mesh of the shared data, G-buffer rasterised on the GPU
  (:meth:`brdfactor.render.renderer.Renderer.gbuffer`; skipped with a note when no
  WebGPU adapter or no mesh is available);

both shaded on the CPU (:func:`~brdfactor.render.reference.shade_gbuffer`) with the
source and with the approximation (its 8-bit storage, negative values clamped to 0 as a
display would) under the fixed camera :data:`CAMERA` and lights :data:`LIGHTS`. For a
scattered source the reference image shades its interpolant — and the separable
baselines are *fitted* to that interpolant (sampled on their texel grid), while the
homomorphic fits see the measurements (``best``: plus down-weighted pairs of the
interpolant, :func:`brdfactor.factor.auto.fit_scattered`), so there the image metrics
favour the baselines. The fair image comparison there is the *held-out* image
(``psnr_sphere_heldout``, :func:`held_out_image_metrics`): each method's K-fold held-out
predictions at the measured pairs, interpolated with the reference's own weights.
"""
from __future__ import annotations

import time

import numpy as np

from .._progress import progress_iter
from ..base.source import BRDFSource, SampleSet, require_source
from ..directions.sampling import sample_pairs
from ..errors import InputError, MissingDependencyError, UnknownChoiceError, unknown_choice
from ..factor.cv import kfold_rows
from ..factor.metrics import errors as error_metrics
from ..formats._scattered_interp import ScatteredInterpolant
from ..render import gpu
from ..render.gpu import GPUUnavailableError
from ..render.meshes import get_mesh
from ..render.metrics import compare
from ..render.reference import raytrace_sphere_gbuffer, shade_gbuffer
from ..render.renderer import Renderer
from ..render.scene import Camera, Light
from ._scattered import is_scattered
from .methods import get_method

#: image scenes
IMAGES = ("sphere", "venus")
#: orbit camera az, el (degrees), distance, fov: the unit sphere fills ~90 % of the frame
CAMERA = (25.0, 22.0, 3.2, 40.0)
#: (direction toward the light, RGB intensity) of the directional lights
LIGHTS = (((-0.9, 1.0, 0.8), (2.6, 2.4, 2.1)), ((1.0, 0.3, 0.9), (0.5, 0.6, 0.75)),
          ((0.3, 0.8, -1.0), (1.4, 1.4, 1.4)))
#: log RMSE clamps the prediction below at this fraction of the reference
LOG_FLOOR_REL = 1e-3
#: metric keys reported flat at the top of an evaluation (8-bit figures)
METRICS = ("rel_rms", "rel_rms_trim", "log_rmse", "cos_rmse", "max_rel")
#: seed stream of the validation pairs
_VAL_STREAM = 0xE7A1


def stored_8bit(approx):
    """The ``quantize`` argument of *approx* stored at 8 bits (its ``storage_8bit``, else unorm8)."""
    return getattr(approx, "storage_8bit", 8)


def brdf_errors(approx, wi, wo, f, valid=None) -> dict:
    """Errors of *approx* at pairs ``wi, wo (N, 3)`` against reference ``f (N, 3)``.

    Returns ``{"float": {...}, "8bit": {...}, "encoding": name}`` with the metrics of the
    module docstring (``count`` the valid entries), ``log_rmse`` with the clamp;
    "8bit" with the textures as stored (:func:`stored_8bit`).
    """
    f = np.asarray(f, dtype=np.float64)
    out = {}
    for key, q in (("float", None), ("8bit", stored_8bit(approx))):
        fh = approx.eval(wi, wo, check=False, quantize=q)
        e = error_metrics(fh, f, valid, wi, wo)
        with np.errstate(invalid="ignore"):
            floor = np.where(np.isfinite(f) & (f > 0), LOG_FLOOR_REL * f, 0.0)
        e["log_rmse"] = error_metrics(np.maximum(np.nan_to_num(fh, nan=0.0), floor), f, valid)["log_rmse"]
        out[key] = e
    out["encoding"] = str(stored_8bit(approx))
    return out


# ----------------------------------------------------------------------------- images
class _Stored(BRDFSource):
    """*approx* as the renderer holds it: textures at *bits* (a ``quantize`` argument),
    values clamped to >= 0."""

    def __init__(self, approx, bits):
        self.approx, self.bits, self.name = approx, bits, getattr(approx, "name", "approx")

    def _eval(self, wi, wo):
        return np.maximum(self.approx.eval(wi, wo, check=False, quantize=self.bits), 0.0)


def image_shape(size) -> tuple:
    """``(width, height)`` of an image size given as a side (int) or ``(width, height)``."""
    if isinstance(size, (tuple, list)):
        return int(size[0]), int(size[1])
    return int(size), int(size)


def scene(size):
    """``(camera, lights)`` of the image metrics at *size* (a side, or ``(width, height)``)."""
    az, el, dist, fov = np.radians(CAMERA[0]), np.radians(CAMERA[1]), CAMERA[2], CAMERA[3]
    eye = dist * np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)])
    w, h = image_shape(size)
    cam = Camera(eye=eye, width=w, height=h, fov_y=fov)
    lights = [Light("directional", np.array(d), np.array(i)) for d, i in LIGHTS]
    return cam, lights


_GBUFFERS: dict = {}


def gbuffer(name: str, size: int):
    """G-buffer of scene *name* at *size* (cached per process). Returns ``(gbuffer, note)``;
    ``gbuffer`` is None (and ``note`` says why) when the scene cannot be made here."""
    if name not in IMAGES:
        raise unknown_choice("image", name, IMAGES)
    key = (name, image_shape(size))
    if key in _GBUFFERS:
        return _GBUFFERS[key]
    cam, _ = scene(size)
    if name == "sphere":
        res = (raytrace_sphere_gbuffer(cam), "CPU ray-traced sphere")
    else:
        res = _venus_gbuffer(cam)
    _GBUFFERS[key] = res
    return res


def _venus_gbuffer(cam):
    try:
        gpu.ensure_runtime_dir()
        if not gpu.available():
            return None, "skipped: no WebGPU adapter"
        mesh = get_mesh("venus")
        gb = Renderer(texture_format="unorm8").gbuffer(mesh, cam)
        return gb, f"GPU G-buffer of {mesh.name} ({mesh.n_triangles:,} triangles, {gpu.adapter_summary()})"
    # optional scene: a missing extra (wgpu, trimesh), no adapter, or no Venus mesh in the
    # shared data (an unknown mesh name) is a note; anything else is a bug and raises
    except (MissingDependencyError, GPUUnavailableError, UnknownChoiceError) as exc:
        return None, f"skipped: {type(exc).__name__}: {exc}"


def image_metrics(source, approx, images=("sphere",), size: int = 256, bits=None) -> dict:
    """PSNR and ꟻLIP of *approx* vs *source* on each scene of *images*, the textures as
    stored (*bits*: a ``quantize`` argument; default the model's 8-bit storage).

    Returns ``{scene: {"psnr", "flip", "psnr_hdr", "rel_error_mean", ..., "note"}}``
    (masked figures: covered pixels only), or ``{scene: {"skipped": note}}``.
    """
    return _compare_images(source, _Stored(approx, stored_8bit(approx) if bits is None else bits), images, size)


def _compare_images(source, test, images, size) -> dict:
    """:func:`image_metrics` of two sources, each shaded as it is."""
    out = {}
    cam, lights = scene(size)
    for name in images:
        gb, note = gbuffer(name, size)
        if gb is None:
            out[name] = {"skipped": note}
            continue
        t0 = time.perf_counter()
        ref_hdr, ref = shade_gbuffer(gb, cam, lights, source)
        test_hdr, test_ldr = shade_gbuffer(gb, cam, lights, test)
        m = compare(ref, test_ldr, ref_hdr, test_hdr, gb.mask)
        out[name] = {"psnr": m.get("psnr_masked", m["psnr"]), "flip": m.get("flip_masked", m["flip"]),
                     "psnr_hdr": m.get("psnr_hdr"), "rel_error_mean": m.get("rel_error_mean"),
                     "rel_error_p99": m.get("rel_error_p99"),
                     "size": int(size) if np.ndim(size) == 0 else list(image_shape(size)), "note": note,
                     "time_s": time.perf_counter() - t0}
    return out


class _AtMeasuredPairs(BRDFSource):
    """Values given at a scattered source's measured pairs, interpolated elsewhere exactly
    as the source interpolates its measurements (:meth:`ScatteredInterpolant.with_values`)."""

    def __init__(self, interpolant, f, name):
        self.interpolant, self.name = interpolant.with_values(f), name

    def _eval(self, wi, wo):
        return self.interpolant(wi, wo)


def held_out_image_metrics(source, f_held_out, images=("sphere",), size: int = 256) -> dict:
    r"""Image metrics of held-out predictions at a scattered source's measured pairs.

    A scattered source's image reference is its interpolant :math:`\hat f = \sum_k w_k(x)
    f_k` of the measurements :math:`f_k` (:class:`ScatteredInterpolant`); the model's
    held-out predictions :math:`\tilde f_k` (each from the fold that did not see pair
    *k*; 8-bit storage, clamped at 0) are interpolated with the same weights
    :math:`w_k(x)`. The interpolant is linear in the values, so the image difference is
    :math:`\sum_k w_k(x) (\tilde f_k - f_k)`: the held-out error at the measurements,
    spread over the image as the measurements cover it. Unlike :func:`image_metrics` —
    whose reference *is* the interpolant that the separable baselines are fitted to — no
    method has seen any value this image is scored on.

    Parameters
    ----------
    source : scattered source with an ``interpolant`` (e.g. CURET)
    f_held_out : (N, 3) array
        Predictions at ``source.samples()``'s pairs, in their order.

    Returns
    -------
    As :func:`image_metrics`; ``{}`` for a source without an interpolant.
    """
    interp = getattr(source, "interpolant", None)
    if interp is None or not images:
        return {}
    test = _AtMeasuredPairs(interp, np.maximum(np.nan_to_num(f_held_out, nan=0.0), 0.0),
                            f"{getattr(source, 'name', 'source')} (held-out predictions)")
    return _compare_images(source, test, images, size)


# ----------------------------------------------------------------------------- evaluate
def _finish(source, approx, val: dict, images, image_size, fit_time=None) -> dict:
    res = {"source": getattr(source, "name", str(source)), "method": approx.meta.get("method"),
           "validation": val}
    for k in METRICS:
        res[k] = val["8bit"].get(k)
        res[k + "_float"] = val["float"].get(k)
    t0 = time.perf_counter()
    ims = image_metrics(source, approx, tuple(images or ()), image_size) if images else {}
    res["images"] = ims
    for name, m in ims.items():
        res[f"psnr_{name}"] = m.get("psnr")
        res[f"flip_{name}"] = m.get("flip")
    res["storage_bytes"] = int(approx.storage_bytes(8))
    res["texels"] = int(approx.texel_count)
    res["fit_time_s"] = float(fit_time if fit_time is not None else approx.meta.get("fit_time_s", float("nan")))
    res["image_time_s"] = time.perf_counter() - t0
    return res


def evaluate(source, approx, *, validation: int = 100_000, seed: int = 0, images=("sphere",),
             image_size: int = 256) -> dict:
    """Errors of a fitted *approx* (FactoredBRDF or SeparableBRDF) against *source*.

    Parameters
    ----------
    source : BRDFSource or spec
    approx : BRDFSource with ``eval(..., quantize=)``, ``storage_bytes``, ``texel_count``
    validation : int
        Fresh random pairs (analytic / dense sources; module docstring).
    seed : int
        Seeds the validation pairs.
    images : sequence of {"sphere", "venus"}
        Scenes of the image metrics (empty: none).
    image_size : int
        Image side in pixels.

    Returns
    -------
    dict (JSON-ready)
        ``rel_rms``, ``rel_rms_trim``, ``log_rmse``, ``cos_rmse``, ``max_rel`` (8-bit
        storage) and ``*_float``; ``validation`` (both, with ``kind`` and ``count``); ``images``
        (per scene) and flat ``psnr_<scene>``, ``flip_<scene>``; ``storage_bytes`` (8-bit),
        ``texels``, ``fit_time_s`` (``approx.meta``), ``image_time_s``.
    """
    source = require_source(source, "evaluate")
    if is_scattered(source):
        ss = source.samples()
        val = brdf_errors(approx, ss.wi, ss.wo, ss.f, ss.valid)
        val["kind"] = f"{len(ss)} measurements (not held out: use cross_validated_evaluate)"
    else:
        n = int(validation)
        if n <= 0:
            raise InputError(f"validation must be a positive count of pairs, got {validation}")
        wi, wo = sample_pairs(n, "uniform", np.random.default_rng([int(seed), _VAL_STREAM]))
        f = np.empty((n, 3))
        for s in range(0, n, 1 << 16):
            f[s:s + 65536] = source.eval(wi[s:s + 65536], wo[s:s + 65536], check=False)
        val = brdf_errors(approx, wi, wo, f)
        val["kind"] = f"{n} fresh random pairs"
    return _finish(source, approx, val, images, image_size)


# ----------------------------------------------------------------------------- cross-validation
class TrainingSource(BRDFSource):
    """The training folds of a scattered source: their measurements, interpolated elsewhere
    (the same modified-Shepard interpolant as the CURET reader,
    :class:`brdfactor.formats._scattered_interp.ScatteredInterpolant`), so baselines that
    sample a grid see only the training data."""

    measured = True

    def __init__(self, ss: SampleSet, like):
        self._ss = ss
        self.name = f"{getattr(like, 'name', 'samples')} (training folds)"
        self.isotropic = bool(getattr(like, "isotropic", False))
        self.reciprocal = bool(getattr(like, "reciprocal", True))
        self.interpolant = ScatteredInterpolant(ss.wi, ss.wo, ss.f, ss.valid, reciprocal=self.reciprocal)

    def samples(self):
        return self._ss

    def _eval(self, wi, wo):
        return self.interpolant(wi, wo)


def subset(ss: SampleSet, rows) -> SampleSet:
    """Rows *rows* of a SampleSet (weights and validity kept)."""
    return SampleSet(ss.wi[rows], ss.wo[rows], ss.f[rows], ss.valid[rows],
                     None if ss.weight is None else ss.weight[rows], dict(ss.meta))


#: seed stream of the evaluation's folds (not the fit's: a method's inner CV differs)
EVALUATION_FOLDS = 0xF01D


def fold_rows(n: int, k: int, seed: int = 0) -> list:
    """Held-out rows of each of *k* folds of *n* measurements
    (:func:`brdfactor.factor.cv.kfold_rows` with the evaluation's stream)."""
    return kfold_rows(np.arange(int(n)), int(k), seed, EVALUATION_FOLDS)


def training_folds(source, ss: SampleSet, k: int, seed: int = 0):
    """``(held-out rows, TrainingSource of the other rows)`` for each of the *k* folds of
    :func:`fold_rows` of a measured *source*'s samples *ss*."""
    for test in fold_rows(len(ss), int(k), seed):
        train = np.setdiff1d(np.arange(len(ss)), test, assume_unique=True)
        yield test, TrainingSource(subset(ss, train), source)


def cross_validated_evaluate(source, method, *, k: int = 5, seed: int = 0, images=("sphere",),
                             image_size: int = 256, progress: bool = False, held_out_images=None):
    """K-fold held-out evaluation of *method* on a measured *source* (e.g. a CURET sample).

    For every fold the method is fitted (:meth:`Method.fit`) to a
    :class:`TrainingSource` of the other K−1 folds and predicts the held-out
    measurements; the BRDF metrics pool all held-out values (every measurement is
    predicted exactly once). The model of the image metrics, storage and fit time is
    fitted to all measurements (reference image: the source's interpolant). The scenes of
    *held_out_images* (default: *images*) are also scored by :func:`held_out_image_metrics`
    (keys ``psnr_<scene>_heldout``, ``flip_<scene>_heldout``).

    Returns
    -------
    result : dict
        As :func:`evaluate`, with ``validation["kind"]`` ``"K-fold held-out measurements"``
        and ``cv_fit_time_s`` (all fold fits).
    model : the model fitted to all measurements
    """
    source = require_source(source, "cross_validated_evaluate")
    method = get_method(method)
    ss = source.samples() if getattr(source, "measured", False) else None
    if ss is None:
        raise InputError(f"{source.name}: cross-validated evaluation needs a measured source with samples")
    preds = {"float": [], "8bit": []}
    rows_all = []
    t_cv = time.perf_counter()
    folds = list(training_folds(source, ss, k, seed))
    for test, training in progress_iter(folds, progress, desc=f"{method.name} CV"):
        model = method.fit(training, seed=seed)
        preds["float"].append(model.eval(ss.wi[test], ss.wo[test], check=False))
        preds["8bit"].append(model.eval(ss.wi[test], ss.wo[test], check=False, quantize=stored_8bit(model)))
        rows_all.append(test)
    t_cv = time.perf_counter() - t_cv
    rows = np.concatenate(rows_all)

    class _Pred:  # replays the held-out predictions through brdf_errors
        storage_8bit = stored_8bit(model)

        def eval(self, wi, wo, check=False, quantize=None):
            return np.vstack(preds["float" if quantize is None else "8bit"])

    val = brdf_errors(_Pred(), ss.wi[rows], ss.wo[rows], ss.f[rows], ss.valid[rows])
    val["kind"] = f"{int(k)}-fold held-out measurements"
    full = method.fit(source, seed=seed)
    res = _finish(source, full, val, images, image_size)
    res["cv_fit_time_s"] = t_cv
    held = np.empty_like(ss.f)
    held[rows] = np.vstack(preds["8bit"])
    scenes = tuple(images or ()) if held_out_images is None else tuple(held_out_images)
    for name, m in held_out_image_metrics(source, held, scenes, image_size).items():
        res["images"][f"{name}_heldout"] = m
        res[f"psnr_{name}_heldout"] = m.get("psnr")
        res[f"flip_{name}_heldout"] = m.get("flip")
    return res, full


def fit_and_evaluate(source, method, *, seed: int = 0, validation: int = 100_000, images=("sphere",),
                     image_size: int = 256, k: int = 5, samples=None):
    """Fit *method* to *source* and evaluate it — cross-validated (K folds) for a scattered
    measured source (:func:`is_scattered`), on fresh pairs otherwise.

    Returns ``(result dict, fitted model)``; ``result["method"]`` is the method's name and
    ``result["protocol"]`` ``"cross-validated"`` or ``"validation pairs"``.
    """
    source = require_source(source, "fit_and_evaluate")
    method = get_method(method)
    if is_scattered(source):
        res, model = cross_validated_evaluate(source, method, k=k, seed=seed, images=images,
                                              image_size=image_size)
        res["protocol"] = "cross-validated"
    else:
        model = method.fit(source, seed=seed, samples=samples)
        res = evaluate(source, model, validation=validation, seed=seed, images=images, image_size=image_size)
        res["protocol"] = "validation pairs"
    res["method"] = method.name
    return res, model
