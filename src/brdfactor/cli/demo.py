"""``brdfactor demo``: the whole pipeline on the default material, in one command.

Fits the anisotropic satin (the 2001 paper's analytic material) with ``fit --auto``: the
representation of least held-out error within the default budget of 6,204 bytes (for the
satin a sum of two α·p(ωi)·q(h)·p(ωo) products; ``--model pqp`` fits the 2001 paper's single
product with 32² maps instead), renders it on the built-in Newell teapot (``teapot``: the mesh registry's default,
res=16, 16,256 triangles, the same mesh as ``brdfactor render --mesh teapot``) under
three lights in real time (wgpu), framed and exposed automatically (as ``render``'s
``--camera auto:25,22`` and ``--exposure auto``), shades the exact BRDF on the same
G-buffer with the CPU reference, and writes to ``out/demo/``:

``satin.bfac``        the factor file (``brdfactor info`` reads it)
``factors.png``       the factor maps p′, q′ enlarged and α, like the paper's results figure
``p.png``, ``q.png``  the maps themselves, enlarged
``render.png``        the real-time (GPU) render of the factored BRDF
``exact.png``         the exact BRDF on the same pixels (CPU reference)
``difference.png``    the ꟻLIP error map between them
``comparison.png``    exact | factored | difference, with the metrics
``render_env.png``    the factored BRDF lit by the built-in ``sky`` environment in real time
                      (:mod:`brdfactor.render.ibl.realtime`; the CPU twin without a GPU)
``summary.json``      fit errors and times, image metrics
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import brdfactor

from .._io import atomic_path, write_text_atomic
from .._optional import require
from ..errors import InputError
from ..factor.auto import DEFAULT_BUDGET, candidate_table, candidates
from ..factor.config import FitConfig, cli_options
from ..factor.io import save
from ..plot.factors import plot_factor_maps, save_texture_pngs
from ..render import gpu
from ..render.ibl.tables import fit_env_table
from ..render.ibl.realtime import prepare_environment, shade_environment
from ..render.images import heatmap, write_png
from ..render.meshes import get_mesh
from ..render.metrics import compare, flip
from ..render.reference import raytrace_sphere_gbuffer, shade_gbuffer
from ..render.renderer import Renderer
from ..render.scene import auto_exposure, tonemap
from ._options import check_writable_folder, one_line_errors, parse_exposure, parse_size
from .fit import parse_budget
from .render import parse_camera, parse_light

EXAMPLES = """\
examples:
  brdfactor demo                                   # satin (fit --auto) on the teapot, into out/demo/
  brdfactor demo -o out/ggx --material ggx:alpha=0.2 --mesh venus --budget 3000
  brdfactor demo --model pqp --resolution 64 --lam 0.01 --size 800x640 --no-progress
"""


def register(sub):
    p = sub.add_parser("demo", help="fit the default material, render it, write out/demo/",
                       description=__doc__.split("\n\n")[0], epilog=EXAMPLES,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    one_line_errors(p)
    p.add_argument("-o", "--out", "--output", dest="out", default="out/demo", metavar="FOLDER",
                   help="output folder (default out/demo)")
    p.add_argument("--material", default="satin", help="source spec to fit (default: satin)")
    p.add_argument("--mesh", default=DEMO_MESH,
                   help="mesh spec (default: teapot, the built-in Newell teapot at the registry's default "
                        "res=16, 16,256 triangles, as in brdfactor render --mesh teapot)")
    p.add_argument("--size", default="1280x1024", metavar="WxH", help="image size (default 1280x1024)")
    p.add_argument("--model", choices=MODELS, default="auto",
                   help="auto (default): fit --auto within --budget; pqp: the 2001 paper's α·p·q·p product "
                        "with --resolution and --lam")
    p.add_argument("--budget", default=None, metavar="BYTES",
                   help=f"8-bit storage of the auto model (default {DEFAULT_BUDGET}, the paper's 2×32×32 maps)")
    p.add_argument("--resolution", default=None, help="texture resolution of --model pqp (default 32)")
    p.add_argument("--lam", default=None, help="smoothness λ of --model pqp, or auto (default 0.1)")
    p.add_argument("--samples", default=None, help="fit samples (default: the fit's default)")
    p.add_argument("--exposure", default="auto", metavar="auto|X",
                   help="exposure of both images (default auto: from the factored render's radiance)")
    p.add_argument("--cpu", action="store_true", help="no GPU: render the ray-traced sphere on the CPU")
    p.add_argument("--no-progress", "--quiet", dest="no_progress", action="store_true",
                   help="no progress bars")
    p.set_defaults(func=run)


#: the fits the demo offers (--model)
MODELS = ("auto", "pqp")
#: --model pqp: the 2001 paper's maps
PQP_DEFAULTS = {"resolution": "32", "lam": "0.1"}
#: the demo's mesh: the registry default of the built-in teapot
DEMO_MESH = "teapot"
#: three lights: a warm key, a cool fill and a rim (directions toward the lights)
DEMO_LIGHTS = ("dir:-0.9,1.0,0.8:2.6,2.4,2.1", "dir:1.0,0.3,0.9:0.5,0.6,0.75", "dir:0.3,0.8,-1.0:1.4")
#: framed automatically, seen from azimuth 25, elevation 22 (fov 40)
DEMO_CAMERA = "auto:25,22"
#: the environment of render_env.png
DEMO_ENV = "sky"


def _comparison_figure(path, exact, test, diff, metrics, title, layout="pqp"):
    matplotlib = require("matplotlib", "the demo's comparison figure")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.6))
    for ax, img, name in zip(axes, (exact, test, diff),
                             ("exact BRDF (CPU reference)", f"factored {layout} (GPU, 8-bit maps)",
                              "ꟻLIP error (0 … 1)")):
        ax.imshow(np.clip(img, 0, 1))
        ax.set_title(name, fontsize=10)
        ax.axis("off")
    fig.suptitle(f"{title} — PSNR {metrics['psnr_masked']:.2f} dB, "
                 f"ꟻLIP {metrics['flip_masked']:.4f} (covered pixels)", fontsize=11)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


def _config(args) -> FitConfig:
    """The fit's options (--resolution, --lam for pqp; --samples), parsed and checked by FitConfig;
    with ``--model auto`` the options it chooses are an error, and --budget is checked."""
    pqp_given = [f"--{k}" for k in PQP_DEFAULTS if getattr(args, k) is not None]
    if args.model == "auto" and pqp_given:
        raise InputError(f"--model auto chooses the resolutions and λ; drop {', '.join(pqp_given)} or add --model pqp")
    if args.model == "pqp" and args.budget is not None:
        raise InputError("--budget is the storage limit of --model auto; drop it with --model pqp")
    args.budget_bytes = DEFAULT_BUDGET if args.budget is None else parse_budget(args.budget)
    given = {"samples": args.samples}
    if args.model == "pqp":
        given.update({k: v if getattr(args, k) is None else getattr(args, k) for k, v in PQP_DEFAULTS.items()})
    parsed = {f.name: meta["parse"](str(given[f.name])) for f, meta in cli_options()
              if f.name in given and given[f.name] is not None}
    return FitConfig(**parsed)


def _prepare(args) -> tuple:
    """Every input checked (and the mesh built) before any work or output.
    -> ``(out, source, config, (w, h), exposure, mesh or None)``."""
    out = check_writable_folder(args.out)
    w, h = parse_size(args.size)
    exposure = parse_exposure(args.exposure)
    parse_camera(DEMO_CAMERA, w, h)
    source = brdfactor.open_source(args.material)
    config = _config(args)
    if args.model == "auto":
        candidates(bool(source.isotropic), args.budget_bytes)  # a budget below every model: before any work
    use_gpu = not args.cpu and gpu.available()
    mesh = get_mesh(args.mesh) if use_gpu else None
    return out, source, config, (w, h), exposure, mesh


def run(args) -> int:
    t_all = time.perf_counter()
    out, source, config, (w, h), exposure, mesh = _prepare(args)
    out.mkdir(parents=True, exist_ok=True)
    res, lam = config.resolution, config.lam
    t0 = time.perf_counter()
    if args.model == "auto":
        print(f"[1/4] fitting {source.name} with fit --auto: the model of least held-out error within "
              f"{args.budget_bytes:,} bytes")
        fac = brdfactor.fit_auto(source, config, budget=args.budget_bytes, progress=not args.no_progress)
        print(candidate_table(fac.meta["auto"]))
    else:
        res_text = f"{res}×{res}" if isinstance(res, int) else str(res)
        print(f"[1/4] fitting {source.name} to α·p(ωi)·q(h)·p(ωo), {res_text} parabolic maps, λ = {lam}")
        fac = brdfactor.fit(source, config, progress=not args.no_progress)
    t_fit = time.perf_counter() - t0
    stem = source.name.replace(":", "_").replace("/", "_")
    save(fac, out / f"{stem}.bfac")

    print("[2/4] drawing the factor maps")
    plot_factor_maps(fac, out / "factors.png", title=f"{source.name}: f ≈ {fac.formula()}")
    save_texture_pngs(fac, out)

    camera = parse_camera(DEMO_CAMERA, w, h, mesh if mesh is not None else get_mesh("sphere"))
    lights = [parse_light(s) for s in DEMO_LIGHTS]
    renderer = None if mesh is None else Renderer(texture_format=fac.storage_8bit)
    t0 = time.perf_counter()
    test, test_hdr, gb, frame_ms, where, exposure = _render(renderer, mesh, fac, camera, lights, exposure)
    t_render = time.perf_counter() - t0
    print("[4/4] shading the exact BRDF on the same pixels (CPU reference) and comparing")
    t0 = time.perf_counter()
    ex_hdr, ex = shade_gbuffer(gb, camera, lights, source, exposure, progress=not args.no_progress)
    t_exact = time.perf_counter() - t0
    metrics = compare(ex, test, ex_hdr, test_hdr, gb.mask)
    _write_images(out, ex, test, metrics, source.name, fac.layout.name)
    env_info = _render_env(renderer, mesh, fac, camera, gb, out / "render_env.png")
    summary = {
        "material": args.material, "model": args.model, "layout": fac.layout.name,
        "resolutions": [list(t.shape[:2]) for t in fac.textures], "auto": fac.meta.get("auto"),
        "mesh": where, "exposure": exposure, "exposure_mode": "auto" if args.exposure == "auto" else "fixed",
        "lam": fac.meta.get("lam", lam), "alpha": (fac.alphas[0] if len(fac.alphas) == 1 else fac.alphas).tolist(),
        "kd": fac.kd.tolist(),
        "storage_bytes_8bit": fac.storage_bytes(8), "fit_seconds": t_fit,
        "fit_errors": fac.meta.get("errors", {}), "render": where, "size": [w, h],
        "gpu_frame_ms": frame_ms, "render_seconds": t_render, "exact_seconds": t_exact,
        "image_metrics": {k: v for k, v in metrics.items() if isinstance(v, (int, float))},
        "environment": env_info,
        "total_seconds": time.perf_counter() - t_all,
    }
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2, default=str) + "\n")
    _print_summary(args, source, fac, summary, metrics, out, stem)
    return 0


def _render(renderer, mesh, fac, camera, lights, exposure) -> tuple:
    """Step 3: the factored BRDF rendered on the GPU (and timed), or with no *renderer*
    shaded on the ray-traced sphere by the CPU reference; exposed automatically when
    *exposure* is "auto". -> ``(image, hdr, G-buffer, ms per frame or None, where, exposure)``."""
    w, h = camera.width, camera.height
    if renderer is None:
        print(f"[3/4] no GPU: shading the ray-traced sphere on the CPU, {w}×{h}, 3 lights")
        gb = raytrace_sphere_gbuffer(camera)
        test_hdr, _ = shade_gbuffer(gb, camera, lights, fac, quantize=fac.storage_8bit)
        e = auto_exposure(test_hdr, gb.mask) if exposure == "auto" else exposure
        return tonemap(test_hdr, e), test_hdr, gb, None, "CPU, sphere", e
    print(f"[3/4] rendering on the GPU ({gpu.adapter_summary()}): {mesh.name}, "
          f"{mesh.n_triangles:,} triangles, {w}×{h}, 3 lights")
    e = 1.0 if exposure == "auto" else exposure
    res = renderer.render(mesh, fac, camera, lights, exposure=e, operator="reinhard")
    if exposure == "auto":
        e = auto_exposure(res.hdr, res.mask)
        res = renderer.render(mesh, fac, camera, lights, exposure=e, operator="reinhard")
    frame_ms = float(np.median(renderer.time_frames(mesh, fac, camera, lights, frames=10, exposure=e)) * 1e3)
    return res.image / 255.0, res.hdr, renderer.gbuffer(mesh, camera), frame_ms, f"GPU, {mesh.name}", e


def _render_env(renderer, mesh, fac, camera, gb, path: Path) -> dict:
    """``render_env.png``: *fac* under :data:`DEMO_ENV` in real time (GPU), or its CPU twin on the
    demo's G-buffer without a GPU; exposed automatically. -> what the summary says of it."""
    t0 = time.perf_counter()
    if renderer is not None:
        res = renderer.render(mesh, fac, camera, [], env=DEMO_ENV)
        hdr, mask, where = res.hdr, res.mask, "GPU"
    else:
        hdr = shade_environment(gb, camera, fac, prepare_environment(DEMO_ENV), fit_env_table(fac),
                                quantize=fac.storage_8bit)
        mask, where = gb.mask, "CPU twin"
    e = auto_exposure(hdr, mask)
    write_png(path, tonemap(hdr, e))
    return {"env": DEMO_ENV, "render": where, "exposure": e, "seconds": time.perf_counter() - t0}


def _write_images(out: Path, ex, test, metrics: dict, title: str, layout: str):
    """render.png, exact.png, difference.png (ꟻLIP map) and comparison.png."""
    diff = heatmap(flip(ex, test)[1], vmax=1.0)
    write_png(out / "render.png", test)
    write_png(out / "exact.png", ex)
    write_png(out / "difference.png", diff)
    _comparison_figure(out / "comparison.png", ex, test, diff / 255.0 if diff.dtype == np.uint8 else diff,
                       metrics, title, layout)


def _pick(d, *keys):
    """``d[k0][k1]...``, or None where a key is missing."""
    for k in keys:
        if isinstance(d, dict) and k in d:
            d = d[k]
        else:
            return None
    return d


def _print_summary(args, source, fac, summary: dict, metrics: dict, out: Path, stem: str):
    """The closing lines: fit, render and comparison figures, the files written."""
    errors = summary["fit_errors"]
    rel = _pick(errors, "validation", "8bit", "rel_rms")
    logr = _pick(errors, "validation", "8bit", "log_rmse")
    t_fit, frame_ms = summary["fit_seconds"], summary["gpu_frame_ms"]
    w, h = summary["size"]
    print()
    print(f"  material       {source.name} ({args.material})")
    sizes = " ".join(f"{h_}×{w_}" for h_, w_ in summary["resolutions"])
    print(f"  factorization  {fac.formula()}: layout {fac.layout.name}, maps {sizes}, "
          f"{fac.storage_bytes(8):,} bytes at 8 bit, α = "
          + "; ".join(np.array2string(np.asarray(a), precision=4) for a in fac.alphas))
    print(f"  fit            {t_fit:.2f} s" + (f", validation (8-bit maps): relative RMS {rel:.3f}, "
                                                f"log RMSE {logr:.3f}" if rel is not None else ""))
    print(f"  render         {summary['render']}, {w}×{h}, exposure {summary['exposure']:.3g}"
          + (f", {frame_ms:.1f} ms/frame" if frame_ms else ""))
    print(f"  vs exact       PSNR {metrics['psnr_masked']:.2f} dB, ꟻLIP {metrics['flip_masked']:.4f} "
          f"(covered pixels)")
    env = summary["environment"]
    print(f"  environment    {env['env']}, {env['render']}, {env['seconds']:.1f} s (render_env.png)")
    maps = " ".join(f"{nm}.png" for nm in fac.layout.texture_names)
    print(f"  wrote          {out}/: {stem}.bfac factors.png {maps} render.png exact.png "
          f"difference.png comparison.png render_env.png summary.json")
    print(f"  total          {summary['total_seconds']:.1f} s")
