"""The measurements behind the real-time environment lighting: error against Monte Carlo.

``python -m brdfactor.render.ibl.study -o study.json`` fits each material of
:data:`MATERIALS` with each model of :data:`MODELS` (``pqp32``: ``brdfactor.fit(spec,
layout="pqp", resolution=32, lam=0.01, samples=50000)``; ``auto``: ``brdfactor.fit_auto(spec)``,
the default of ``brdfactor fit --auto``), and for each mesh (the sphere, the Venus) and
environment of :data:`ENVIRONMENTS` (``sky`` and the three shared maps) writes

* ``realtime_vs_mc``: the GPU's real-time render (default variant) against a Monte Carlo
  reference of the *same factored model* (:func:`monte_carlo`);
* ``variants``: the same for the CPU twins of the other variants (1/4 taps, SH or layer
  diffuse, no key lights) and for the environment as 64 / 256 median-cut lights with the
  exact per-light loop (the "many lights" approach); ``--no-variants`` skips them;
* ``factored_vs_exact_env``: Monte Carlo of the factored model against Monte Carlo of the
  exact BRDF, and ``factored_vs_exact_points``: the same two under the render command's
  three default lights (CPU reference, no noise);
* ``gpu_vs_cpu``: the GPU render against its CPU twin;
* ``targets``: real-time vs its own Monte Carlo ≥ :data:`TARGET_RT_DB`, and factored vs
  exact under the environment within :data:`TARGET_GAP_DB` of the point-light figure
  (:func:`targets`).

Figures are PSNR (dB) and ꟻLIP of the tone-mapped images, both exposed from the reference
(:func:`~.compare.image_figures`). Each Monte Carlo comparison states its noise:
``psnr_noise_ceiling`` is the PSNR that the Monte Carlo noise of the compared images alone
scores (one draw of their combined standard error), and ``psnr_noise_corrected`` the figure
with that noise's mean square error taken out (:func:`noise_corrected`).

The exact BRDF's reference is sampled by MIS of the environment and of a *guide* BRDF
sampler (``--exact-sampler``): the factored sampler (Lawrence et al. 2004) of one of the
fitted models, mixed with :data:`EXACT_COSINE_SHARE` of cosine sampling, or plain cosine
sampling; ``best`` (default) takes the one of least noise in a short pilot
(:func:`choose_guide`). Any guide gives an unbiased estimate (the environment technique
covers every direction the environment lights); a guide close to the exact lobe only
lowers its noise.

``--cache DIR`` keeps the fitted models (``MATERIAL-MODEL.bfac``) and the Monte Carlo
images (``.npz``) there, so that a rerun neither refits nor reintegrates.
"""
from __future__ import annotations

import argparse
import functools
import json
import os
import time
from typing import NamedTuple

import numpy as np

import brdfactor

from ..._io import savez_atomic, write_text_atomic
from ..._json import to_jsonable
from ...errors import InputError
from ...factor.bfac import save as save_bfac
from ..meshes import get_mesh
from ..reference import shade_gbuffer
from ..renderer import Renderer
from ..scene import Light, fit_camera
from .compare import image_figures
from .factored import FactoredSampler
from .lights import median_cut
from .lobefit import fit_view_table
from .montecarlo import integrate_gbuffer, integrate_until
from .prefilter import DEFAULT_HEIGHT
from .realtime import prepare_environment, shade_environment

#: name -> source spec (paths under the shared data folder)
MATERIALS = {"satin": "satin", "phenolic": "merl-nbrdf/specular-red-phenolic.h5",
             "aluminium": "merl-nbrdf/aluminium.h5", "malachite": "rgl/cc_green_malachite_rgb.bsdf"}
#: the built-in sky and the three shared maps (Poly Haven, 1k)
ENVIRONMENTS = ("sky", "envmaps/royal_esplanade_1k.hdr", "envmaps/venice_sunset_1k.hdr",
                "envmaps/pedestrian_overpass_1k.hdr")
MESHES = {"sphere": "sphere:res=64", "venus": "venus@90000"}
#: the render command's default lights (direction toward the light, irradiance)
POINT_LIGHTS = (((-1, 1, 0.7), 3.0), ((1, 0.2, 0.8), 0.6), ((0.4, 0.6, -1), 1.5))
#: cosine share of the guide sampler of the exact BRDF's reference, and spp of the pilot that picks it
EXACT_COSINE_SHARE, PILOT_SPP = 0.25, 32
#: seed of the exact reference (the factored one's is 0, the pilot's 1): independent noise, so
#: that the two images' standard errors add and the noise correction holds
EXACT_SEED = 2
#: real-time vs its own Monte Carlo at least this (dB); factored vs exact under the
#: environment within this of the point-light figure (dB)
TARGET_RT_DB, TARGET_GAP_DB = 35.0, 1.0
#: a figure within this of its noise ceiling is noise-limited (the noise is half its error or more)
NOISE_MARGIN_DB = 10.0 * np.log10(2.0)


def _shared(spec: str) -> str:
    root = os.environ.get("BRDFACTOR_SHARED_DATA", "../shared/data")
    return spec if "/" not in spec else os.path.join(root, spec)


def fit(spec: str):
    """The ``pqp32`` model: pqp, 32² parabolic maps, λ = 0.01, 50 000 samples."""
    return brdfactor.fit(spec, layout="pqp", resolution=32, lam=0.01, samples=50000, validation=0, progress=False)


def fit_auto(spec: str):
    """The ``auto`` model: ``brdfactor fit --auto`` (least held-out error within the default budget)."""
    return brdfactor.fit_auto(spec, progress=False)


#: model name -> its fit of a source spec
MODELS = {"pqp32": fit, "auto": fit_auto}


def fitted_model(name: str, spec: str, model: str, cache: str | None = None):
    """The *model* fit of material *name* (source *spec*), from ``cache/NAME-MODEL.bfac``
    when there, else fitted (and saved there when *cache* is given)."""
    if model not in MODELS:
        raise InputError(f"unknown model {model!r} (valid: {', '.join(MODELS)})")
    path = None if cache is None else os.path.join(cache, f"{name}-{model}.bfac")
    if path is not None and os.path.isfile(path):
        return brdfactor.load_factored(path)
    fac = MODELS[model](spec)
    if path is not None:
        os.makedirs(cache, exist_ok=True)
        save_bfac(fac, path)
    return fac


def model_summary(fac) -> dict:
    """Layout, maps, resolutions, kd and 8-bit storage of a fitted model."""
    return {"layout": fac.layout.name, "maps": [m.spec() for m in fac.maps],
            "resolutions": [list(t.shape[:2]) for t in fac.textures],
            "kd": None if fac.kd is None else [float(k) for k in np.ravel(fac.kd)],
            "storage_bytes": int(fac.storage_bytes(8)),
            "auto_selected": (fac.meta.get("auto") or {}).get("selected")}


class Reference(NamedTuple):
    """A Monte Carlo image: radiance and standard error ``(H, W, 3)``, spp, noise levels, seconds,
    the BRDF technique used (``guide``) and the pilot noise of each candidate (``pilot``, JSON)."""

    radiance: np.ndarray
    stderr: np.ndarray
    spp: int
    noise: float
    mean_rel_stderr: float
    time_s: float
    guide: str = "own"
    pilot: str = "{}"

    def summary(self) -> dict:
        return {"spp": int(self.spp), "noise": float(self.noise), "mean_rel_stderr": float(self.mean_rel_stderr),
                "time_s": float(self.time_s), "sampler": self.guide, "pilot_noise": json.loads(self.pilot)}


def guide_sampler(guide):
    """The BRDF technique of the exact reference: cosine sampling (*guide* None) or the
    factored sampler of the model *guide* with :data:`EXACT_COSINE_SHARE` of cosine."""
    return None if guide is None else FactoredSampler(guide, cosine=EXACT_COSINE_SHARE)


def choose_guide(gbuffer, camera, env: str, source, guides: dict, spp: int = PILOT_SPP) -> tuple:
    """The guide of least relative pixel noise in a pilot of *spp* spp (seed 1, independent of the
    reference's seed 0): ``(name, {name: pilot noise})``; *guides*: name -> model or None (cosine)."""
    if len(guides) == 1:
        return next(iter(guides)), {}
    pilot = {name: float(integrate_gbuffer(gbuffer, camera, env, source, spp=spp, seed=1,
                                           brdf_sampler=guide_sampler(g)).noise) for name, g in guides.items()}
    return min(pilot, key=pilot.get), pilot


def _load(path: str) -> Reference:
    with np.load(path) as z:
        return Reference(z["radiance"], z["stderr"], int(z["spp"]), float(z["noise"]), float(z["mean_rel_stderr"]),
                         float(z["time_s"]), str(z["guide"]), str(z["pilot"]))


def monte_carlo(gbuffer, camera, env: str, source, *, noise: float, max_spp: int, guides: dict | None = None,
                seed: int = 0, path: str | None = None) -> Reference:
    """*source* under *env* by MIS Monte Carlo to relative pixel noise *noise* (or *max_spp*), *seed*.

    The BRDF technique is the source's own (:func:`~.mis.brdf_sampler`) without *guides*, else
    :func:`guide_sampler` of the guide :func:`choose_guide` picks among *guides*. The image is
    read from / written to the ``.npz`` *path* when given.
    """
    if path is not None and os.path.isfile(path):
        return _load(path)
    name, pilot = ("own", {}) if not guides else choose_guide(gbuffer, camera, env, source, guides)
    res = integrate_until(gbuffer, camera, env, source, target=noise, max_spp=max_spp,
                          start_spp=min(32, max_spp), seed=seed, brdf_sampler=guide_sampler(guides[name]) if guides else None)
    ref = Reference(np.asarray(res.radiance, dtype=np.float64), np.asarray(res.stderr, dtype=np.float64),
                    int(res.spp), float(res.noise), float(res.mean_rel_stderr), float(res.time_s), name,
                    json.dumps(pilot))
    if path is not None:
        savez_atomic(path, **{k: np.asarray(v) for k, v in ref._asdict().items()})
    return ref


def noise_corrected(psnr_db: float, ceiling_db: float) -> float | None:
    r"""The PSNR with the Monte Carlo noise's mean square error taken out:
    :math:`-10\log_{10}(10^{-p/10} - 10^{-c/10})` for the measured *p* and the noise
    ceiling *c*; None when the noise is at least half the measured error
    (:math:`p > c -` :data:`NOISE_MARGIN_DB`): the figure is then the noise's, not the image's."""
    if psnr_db > ceiling_db - NOISE_MARGIN_DB:
        return None
    mse = 10.0 ** (-psnr_db / 10.0) - 10.0 ** (-ceiling_db / 10.0)
    return float(-10.0 * np.log10(mse))


def figures(ref, test, mask, stderr=None) -> dict:
    """:func:`~.compare.image_figures`, plus ``psnr_noise_corrected`` when *stderr* is given."""
    out = image_figures(ref, test, mask, stderr=stderr)
    if stderr is not None:
        out["psnr_noise_corrected"] = noise_corrected(out["psnr"], out["psnr_noise_ceiling"])
    return out


def _variants(gb, cam, fac, env, ref, mask, stderr, rows: int = DEFAULT_HEIGHT) -> dict:
    """CPU twins of the other real-time variants, and median-cut lights, against *ref*
    (the layers *rows* rows)."""
    out = {}
    lit = {True: prepare_environment(env, height=rows), False: prepare_environment(env, key_lights=False, height=rows)}
    for taps in (1, 4):
        table = fit_view_table(fac, taps=taps)
        for keys in (True, False):
            for diffuse in ("sh", "layer"):
                img = shade_environment(gb, cam, fac, lit[keys], table, diffuse=diffuse)
                out[f"taps{taps}_{diffuse}{'' if keys else '_nokeys'}"] = image_figures(ref, img, mask, stderr=stderr)
    for n in (64, 256):
        img = shade_gbuffer(gb, cam, median_cut(env, n), fac)[0]
        out[f"median_cut_{n}"] = image_figures(ref, img, mask, stderr=stderr)
    return out


def _psnr_for_target(fig: dict) -> float | None:
    """The figure a target is judged on: noise-corrected when the noise is known (None when
    noise-limited), the plain PSNR of a noise-free comparison."""
    return fig.get("psnr_noise_corrected") if "psnr_noise_ceiling" in fig else fig["psnr"]


def _realtime_met(fig: dict | None) -> bool | None:
    """Real-time vs Monte Carlo ≥ :data:`TARGET_RT_DB`: met when the measured PSNR is (noise only
    lowers it) or the noise-corrected one is; None when noise-limited below the target."""
    if fig is None:
        return None
    if fig["psnr"] >= TARGET_RT_DB:
        return True
    corrected = fig.get("psnr_noise_corrected")
    return None if corrected is None else bool(corrected >= TARGET_RT_DB)


def targets(case: dict) -> dict:
    """The two targets of one case: ``realtime_ge_35db`` (:func:`_realtime_met`), and
    ``env_gap_db`` = env − point-light PSNR of factored vs exact (the env figure
    noise-corrected), ``env_within_1db`` = ``|gap| ≤ 1`` (the issue's words) and
    ``env_no_worse_1db`` = ``gap ≥ −1`` (the environments show no more factorization error
    than the point lights, give or take 1 dB; met too when the *measured* env figure is, as
    noise only lowers it); None where a figure is missing or noise-limited (the target cannot
    be judged)."""
    rt = case.get("realtime_vs_mc")
    fig = case["factored_vs_exact_env"]
    env = _psnr_for_target(fig)
    pts = case["factored_vs_exact_points"]["psnr"]
    gap = None if env is None else env - pts
    no_worse = True if fig["psnr"] >= pts - TARGET_GAP_DB else None if gap is None else bool(gap >= -TARGET_GAP_DB)
    return {"realtime_db": None if rt is None else _psnr_for_target(rt), "realtime_ge_35db": _realtime_met(rt),
            "env_db": env, "points_db": pts, "env_gap_db": gap,
            "env_within_1db": None if gap is None else bool(abs(gap) <= TARGET_GAP_DB),
            "env_no_worse_1db": no_worse}


#: the exact reference's sampler options: a guide, or ``best`` (:func:`choose_guide` among all)
EXACT_SAMPLERS = ("cosine", *MODELS, "best")


def exact_guides(exact_sampler: str, facs: dict, fit_model) -> dict:
    """The candidate guides (name -> model, None for cosine) of *exact_sampler* (one of
    :data:`EXACT_SAMPLERS`): the study's models *facs*, others by ``fit_model(name)``."""
    if exact_sampler not in EXACT_SAMPLERS:
        raise InputError(f"unknown exact sampler {exact_sampler!r} (valid: {', '.join(EXACT_SAMPLERS)})")
    if exact_sampler == "cosine":
        return {"cosine": None}
    if exact_sampler == "best":
        return {"cosine": None, **facs}
    return {exact_sampler: facs[exact_sampler] if exact_sampler in facs else fit_model(exact_sampler)}


def _realtime(renderer, mesh, fac, cam, gb, env: str) -> tuple:
    """The GPU render of *fac* under *env* (HDR), its seconds, lobe table and CPU twin, and None;
    or ``(None, None, None, None, message)`` when the renderer cannot shade this model."""
    t0 = time.perf_counter()
    try:
        rt = renderer.render(mesh, fac, cam, [], env=env).hdr
    except InputError as exc:
        return None, None, None, None, str(exc)
    t_rt = time.perf_counter() - t0
    table = renderer.env_binder().table(fac)[0]
    twin = shade_environment(gb, cam, fac, renderer.lighting(env), table, quantize=fac.storage_8bit)
    return rt, t_rt, table, twin, None


def mc_options(exact_sampler: str = "best", noise: float = 0.02, max_spp: int = 8192,
               max_spp_exact: int | None = None) -> tuple:
    """The Monte Carlo settings of :func:`run` / :func:`study_case` (``**mc``), defaults filled in:
    ``(exact_sampler, noise, max_spp, max_spp_exact)``; an unknown name is a TypeError."""
    return exact_sampler, float(noise), int(max_spp), max_spp_exact


def study_case(renderer, fac, exact, mesh, env: str, *, size: int = 96, guides=None, variants: bool = True,
               cache_paths=(None, None), memo: dict | None = None, **mc) -> dict:
    """Every figure of one (material, model, mesh, environment) (module docstring);
    *cache_paths*: the ``.npz`` of the factored and of the exact Monte Carlo image, or None;
    *memo*: exact references by (source, mesh, environment, size), shared by the models;
    ``**mc``: ``noise``, ``max_spp``, ``max_spp_exact`` (:func:`mc_options`)."""
    _, noise, max_spp, max_spp_exact = mc_options(**mc)
    cam = fit_camera(mesh.positions, size, size, azimuth=20.0, elevation=15.0)
    gb = renderer.gbuffer(mesh, cam)
    rt, t_rt, table, twin, error = _realtime(renderer, mesh, fac, cam, gb, env)
    mc_fac = monte_carlo(gb, cam, env, fac, noise=noise, max_spp=max_spp, path=cache_paths[0])
    memo = {} if memo is None else memo
    key = (id(exact), mesh.name, env, size)
    if key not in memo:
        memo[key] = monte_carlo(gb, cam, env, exact, noise=noise, max_spp=max_spp_exact or max_spp,
                                guides=guides or {"cosine": None}, seed=EXACT_SEED, path=cache_paths[1])
    mc_ex = memo[key]
    lights = [Light("directional", d, [e] * 3) for d, e in POINT_LIGHTS]
    pl_fac, pl_ex = (shade_gbuffer(gb, cam, lights, s)[0] for s in (fac, exact))
    m = np.asarray(gb.mask, dtype=bool)
    both = np.sqrt(mc_ex.stderr ** 2 + mc_fac.stderr ** 2)
    case = {"pixels": int(m.sum()), "size": size, "mc_factored": mc_fac.summary(), "mc_exact": mc_ex.summary(),
            "factored_vs_exact_env": figures(mc_ex.radiance, mc_fac.radiance, m, stderr=both),
            "factored_vs_exact_points": image_figures(pl_ex, pl_fac, m)}
    if error is not None:  # the shader cannot render this model: only the factorization error
        case["realtime_error"] = error
        case["targets"] = targets(case)
        return case
    case.update({"realtime_seconds_first_frame": t_rt,
                 "table": {"method": table.method, "taps": table.taps, "pattern": getattr(table, "pattern", None),
                           "planar": table.planar,
                           "eccentricity": getattr(table, "eccentricity", None), "probe": getattr(table, "probe", None)},
                 "realtime_vs_mc": figures(mc_fac.radiance, rt, m, stderr=mc_fac.stderr),
                 "gpu_vs_cpu": image_figures(twin, rt, m)})
    if variants:
        case["variants"] = _variants(gb, cam, fac, env, mc_fac.radiance, m, mc_fac.stderr, renderer.env_rows)
    case["targets"] = targets(case)
    return case


def _env_name(env: str) -> str:
    return os.path.basename(env).split(".")[0]


def _mc_path(cache, what: str, material: str, mesh: str, env: str, size: int, noise: float, spp: int,
             sampler: str = "") -> str | None:
    """The ``.npz`` of one Monte Carlo image in *cache* (None without a cache)."""
    if cache is None:
        return None
    tag = f"{material}-{what}-{mesh}-{_env_name(env)}-{size}px-n{noise:g}-s{spp}{'-' + sampler if sampler else ''}"
    return os.path.join(cache, "mc", tag + ".npz")


def parse_sizes(text: str, meshes) -> dict:
    """``"96"`` (every mesh) or ``"sphere=64,venus=128"`` (others: 96) -> mesh -> image side."""
    text = str(text)
    if "=" not in text:
        return {m: int(text) for m in meshes}
    sizes = {m: 96 for m in meshes}
    for item in text.split(","):
        key, _, value = item.partition("=")
        sizes[key.strip()] = int(value)
    return sizes


def run(out: str, materials=None, envs=ENVIRONMENTS, meshes=None, *, models=("pqp32",), sizes=None,
        cache: str | None = None, variants: bool = True, renderer=None, env_rows: int = DEFAULT_HEIGHT,
        **mc) -> dict:
    """The whole study, written to *out* (JSON) after every case.

    Parameters
    ----------
    out : str
        The JSON file.
    materials, envs, meshes : sequences of str
        Keys of :data:`MATERIALS`, environment specs, keys of :data:`MESHES` (default: all).
    models : sequence of str
        Keys of :data:`MODELS`.
    sizes : dict, optional
        Mesh -> image side (default 96 for all).
    cache : str, optional
        Folder of the fitted models and Monte Carlo images (module docstring).
    exact_sampler : str (in ``**mc``)
        One of :data:`EXACT_SAMPLERS`: the guide of the exact reference (``best``: the pilot's
        choice among cosine and the study's models, per mesh and environment).
    noise, max_spp, max_spp_exact : float, int, int (in ``**mc``, :func:`mc_options`)
        The Monte Carlo target (relative pixel noise) and most spp (of the exact BRDF's reference:
        *max_spp_exact*, default *max_spp*).
    variants : bool
        Also measure the other real-time variants.
    renderer : Renderer, optional
        The GPU renderer (default: a new one, ``rgba32float`` HDR output, *env_rows*).
    env_rows : int
        Rows of the prefiltered layers of a new renderer (``Renderer(env_rows=…)``).
    """
    exact_sampler, noise, max_spp, max_spp_exact = mc_options(**mc)
    materials, meshes = list(materials or MATERIALS), list(meshes or MESHES)
    exact_guides(exact_sampler, {m: None for m in MODELS}, None)  # checks the name
    sizes = sizes or {m: 96 for m in meshes}
    renderer = renderer or Renderer(hdr_format="rgba32float", env_rows=env_rows)
    options = {"models": list(models), "sizes": sizes, "env_rows": renderer.env_rows, "noise": noise, "max_spp": max_spp,
               "max_spp_exact": max_spp_exact or max_spp, "exact_sampler": exact_sampler,
               "exact_cosine_share": EXACT_COSINE_SHARE, "variants": variants}
    result, memo = {"options": options, "models": {}, "cases": {}}, {}
    for name in materials:
        spec = _shared(MATERIALS[name])
        exact = brdfactor.open_source(spec)
        facs = {model: fitted_model(name, spec, model, cache) for model in models}
        guides = exact_guides(exact_sampler, facs, functools.partial(fitted_model, name, spec, cache=cache))
        result["models"][name] = {model: model_summary(f) for model, f in facs.items()}
        for mesh_name in meshes:
            mesh = get_mesh(MESHES[mesh_name])
            for env in envs:
                for model, fac in facs.items():
                    key = f"{name}/{model}/{mesh_name}/{_env_name(env)}"
                    size = sizes[mesh_name]
                    paths = (_mc_path(cache, model, name, mesh_name, env, size, noise, max_spp),
                             _mc_path(cache, "exact", name, mesh_name, env, size, noise,
                                      max_spp_exact or max_spp, exact_sampler))
                    t0 = time.perf_counter()
                    case = study_case(renderer, fac, exact, mesh, _shared(env), size=size, noise=noise,
                                      max_spp=max_spp, max_spp_exact=max_spp_exact, guides=guides,
                                      variants=variants, cache_paths=paths, memo=memo)
                    case["seconds"] = time.perf_counter() - t0
                    result["cases"][key] = case
                    _print_case(key, case)
                    write_text_atomic(out, json.dumps(to_jsonable(result), indent=1) + "\n")
    return result


def _print_case(key: str, case: dict) -> None:
    t = case["targets"]
    print(key, {k: round(case[k]["psnr"], 2) for k in ("realtime_vs_mc", "factored_vs_exact_env",
                                                       "factored_vs_exact_points", "gpu_vs_cpu") if k in case},
          case.get("realtime_error", ""),
          f"gap {t['env_gap_db'] if t['env_gap_db'] is None else round(t['env_gap_db'], 2)}",
          f"noise {case['mc_factored']['noise']:.3g}/{case['mc_exact']['noise']:.3g}",
          f"{case['seconds']:.0f} s", flush=True)


def _fmt(x, digits: int = 1) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def _yes(flag, why: str = "noise") -> str:
    return f"n/a ({why})" if flag is None else ("yes" if flag else "**no**")


def _rt_cells(case: dict) -> list:
    """Real-time vs Monte Carlo: PSNR (ceiling), ꟻLIP, target met; or why there is none."""
    rt = case.get("realtime_vs_mc")
    if rt is None:
        return ["not rendered", "–", _yes(None, "shader")]
    table = case.get("table") or {}
    method = table.get("method", "lobe") + (f" {table['taps']}" if table.get("method") == "fis" else "")
    return [f"{rt['psnr']:.1f} ({rt['psnr_noise_ceiling']:.1f}) {method}", f"{rt['flip']:.3f}",
            _yes(case["targets"]["realtime_ge_35db"])]


def _env_cells(case: dict) -> list:
    """Factored vs exact: env PSNR (noise-corrected; ceiling), point lights, gap, target met."""
    fe, t = case["factored_vs_exact_env"], case["targets"]
    return [f"{fe['psnr']:.1f} ({_fmt(fe['psnr_noise_corrected'])}; {fe['psnr_noise_ceiling']:.1f})",
            f"{t['points_db']:.1f}", _fmt(t["env_gap_db"]), _yes(t["env_within_1db"])]


#: the columns of :func:`case_table`
SUMMARY_COLUMNS = ("material", "mesh", "environment", "RT vs MC dB (ceiling) method", "RT ꟻLIP", "RT ≥ 35 dB?",
                   "fac vs exact env dB (noise-corr.; ceiling)", "fac vs exact points dB", "gap dB",
                   "within 1 dB?", "MC noise fac / exact (spp)", "exact sampler")


def case_table(cases: dict) -> list:
    """Markdown lines: one row per case of *cases* (key ``material/model/mesh/env``)."""
    lines = ["| " + " | ".join(SUMMARY_COLUMNS) + " |", "|" + "---|" * len(SUMMARY_COLUMNS)]
    for key, c in cases.items():
        name, _, mesh, env = key.split("/")
        mf, me = c["mc_factored"], c["mc_exact"]
        noise = f"{100 * mf['noise']:.1f} % / {100 * me['noise']:.1f} % ({mf['spp']} / {me['spp']})"
        lines.append("| " + " | ".join([name, mesh, env] + _rt_cells(c) + _env_cells(c) + [noise, me["sampler"]])
                     + " |")
    return lines


def verdicts(cases: dict) -> dict:
    """Per ``material/model``: how many cases meet each target, fail it, or cannot be judged."""
    out = {}
    for key, c in cases.items():
        name, model = key.split("/")[:2]
        v = out.setdefault(f"{name}/{model}", {"realtime": [0, 0, 0], "env": [0, 0, 0], "env_no_worse": [0, 0, 0]})
        t = targets(c)
        for what, flag in (("realtime", t["realtime_ge_35db"]), ("env", t["env_within_1db"]),
                           ("env_no_worse", t["env_no_worse_1db"])):
            v[what][0 if flag is True else 1 if flag is False else 2] += 1
    return out


def _verdict_lines(cases: dict) -> list:
    lines = ["| material / model | RT ≥ 35 dB: met / not / n/a | env within 1 dB of points: met / not / n/a "
             "| env no worse than points − 1 dB: met / not / n/a |", "|---|---|---|---|"]
    for key, v in verdicts(cases).items():
        cells = (" / ".join(map(str, v[k])) for k in ("realtime", "env", "env_no_worse"))
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return lines


def summary_markdown(result: dict) -> str:
    """The study as Markdown: the options, the verdicts per material and model, and one table per
    model with a row per case (module docstring's figures and targets)."""
    o = result["options"]
    lines = [f"Options: {json.dumps(o)}.", "", "Targets per material and model (cases):", ""]
    lines += _verdict_lines(result["cases"])
    for model in o["models"]:
        cases = {k: c for k, c in result["cases"].items() if k.split("/")[1] == model}
        lines += ["", f"### Model `{model}`", ""] + case_table(cases)
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m brdfactor.render.ibl.study", description=__doc__.split("\n\n")[0])
    p.add_argument("-o", "--out", default="ibl-study.json")
    p.add_argument("--materials", default=",".join(MATERIALS))
    p.add_argument("--meshes", default=",".join(MESHES))
    p.add_argument("--envs", default=",".join(ENVIRONMENTS))
    p.add_argument("--model", default="pqp32", help=f"comma-separated models of {', '.join(MODELS)} (default pqp32)")
    p.add_argument("--size", default="96", help="image side: 96, or per mesh: sphere=64,venus=128")
    p.add_argument("--noise", type=float, default=0.02)
    p.add_argument("--max-spp", type=int, default=8192)
    p.add_argument("--max-spp-exact", type=int, default=None, help="most spp of the exact BRDF's reference")
    p.add_argument("--exact-sampler", default="best", choices=EXACT_SAMPLERS,
                   help="guide of the exact reference's BRDF sampling (default best: the least noisy in a "
                        "pilot among cosine and the models)")
    p.add_argument("--cache", metavar="DIR", help="keep fitted models (.bfac) and Monte Carlo images here")
    p.add_argument("--no-variants", action="store_true", help="skip the other real-time variants")
    p.add_argument("--summary", metavar="FILE.md", help="also write the tables as Markdown")
    p.add_argument("--env-rows", type=int, default=DEFAULT_HEIGHT,
                   help=f"rows of the prefiltered layers (default {DEFAULT_HEIGHT})")
    a = p.parse_args(argv)
    meshes = a.meshes.split(",")
    result = run(a.out, a.materials.split(","), a.envs.split(","), meshes, models=a.model.split(","),
                 sizes=parse_sizes(a.size, meshes), cache=a.cache, exact_sampler=a.exact_sampler, noise=a.noise,
                 max_spp=a.max_spp, max_spp_exact=a.max_spp_exact, variants=not a.no_variants,
                 env_rows=a.env_rows)
    if a.summary:
        write_text_atomic(a.summary, summary_markdown(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
