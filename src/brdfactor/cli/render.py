"""``brdfactor render SOURCE -o out.png``: render a factor file or any BRDF source.

A :class:`~brdfactor.factor.FactoredBRDF` is rendered on the GPU (wgpu, the real-time
path). Any other source is shaded by the CPU reference
(:mod:`brdfactor.render.reference`) on a G-buffer from the GPU's G-buffer pass; with
no WebGPU adapter (or ``--cpu``), on the exact ray-traced sphere (``--mesh sphere``
only). ``--compare-exact SOURCE`` also shades the exact source on the same G-buffer
and writes ``OUT_exact.png``, ``OUT_diff.png`` (the ꟻLIP error map) and
``OUT_metrics.json`` (PSNR, ꟻLIP, HDR errors), also printed.

``--env FILE|white|sky|studio`` lights the scene by an environment (``--env-rotate``,
``--env-intensity``; point lights only where ``--light`` is given): a factored BRDF in
real time (:mod:`brdfactor.render.ibl.realtime`, its layers ``--env-rows`` rows; its CPU twin
without a GPU), any other
source — and the exact source of ``--compare-exact`` — by Monte Carlo
(:mod:`brdfactor.render.ibl`, to ``--mc-noise``). ``-o out.exr`` / ``out.pfm`` / ``out.hdr``
writes the linear radiance (before exposure and tone mapping) instead of a PNG.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._io import write_text_atomic
from .._json import to_jsonable
from ..errors import InputError, SpecError
from ..factor.model import FactoredBRDF
from ..registry import open_source
from ..render import gpu
from ..render.envmaps import get_envmap, write_linear_image
from ..render.ibl.compare import DEFAULT_MAX_SPP, DEFAULT_NOISE, monte_carlo_image
from ..render.ibl.prefilter import DEFAULT_HEIGHT, MAX_HEIGHT
from ..render.ibl.realtime import check_rows, prepare_environment, shade_environment
from ..render.ibl.tables import METHODS as ENV_METHODS
from ..render.ibl.tables import fit_env_table
from ..render.images import heatmap, write_hdr, write_png
from ..render.meshes import BUILTIN, get_mesh
from ..render.metrics import compare, flip
from ..render.reference import raytrace_sphere_gbuffer, shade_gbuffer
from ..render.renderer import Renderer
from ..render.scene import Camera, Light, auto_exposure, fit_camera, orbit_direction, tonemap
from ._options import check_output, one_line_errors, parse_exposure, parse_size

LIGHT_HELP = """\
light, repeatable: KIND:x,y,z[:r,g,b | :i] with KIND 'dir' (x,y,z the direction toward
the light; intensity = irradiance at normal incidence) or 'point' (x,y,z the position;
intensity in W/sr, falling off as 1/d^2); the intensity is an RGB triple or one grey
value (default 1). Example: --light dir:-0.5,0.8,1:3 --light point:0,2,2:8,8,6.
Default: three directional lights (key dir:-1,1,0.7:3, fill dir:1,0.2,0.8:0.6,
rim dir:0.4,0.6,-1:1.5)."""

CAMERA_HELP = """\
camera: 'auto' (default: frame the mesh, seen from azimuth 20, elevation 15, fov 40),
'auto:AZIMUTH,ELEVATION[,FOV]' (frame it from there), 'AZIMUTH,ELEVATION,DISTANCE[,FOV]'
(degrees, degrees, units, degrees: an orbit about the origin, y up, azimuth 0 looking
down -z from +z; meshes are scaled into the unit sphere) or space-separated key=value
items 'eye=x,y,z target=x,y,z up=x,y,z fov=F'."""

EXAMPLES = """\
examples:
  brdfactor render satin.bfac --mesh teapot -o satin.png --compare-exact satin
  brdfactor render ggx:alpha=0.2 --mesh venus --size 800x800 -o ggx.png --exposure 2
  brdfactor render satin.bfac --mesh venus --env sky --env-rotate 90 -o venus.exr --compare-exact satin
"""

DESCRIPTION = """\
Render a factor file or any BRDF source on a mesh and write a PNG.

A factored BRDF (factor file) is rendered on the GPU (wgpu, the real-time path). Any
other source is shaded by the CPU reference on a G-buffer from the GPU's G-buffer
pass; with no WebGPU adapter (or --cpu), on an exactly ray-traced sphere (--mesh
sphere only). --compare-exact SOURCE also shades SOURCE on the same G-buffer and
writes OUT_exact.png, OUT_diff.png (the FLIP error map, magma, 0..1) and
OUT_metrics.json (PSNR, FLIP, HDR PSNR and relative errors), also printed.

--env lights the scene by an environment (a .hdr/.exr/.pfm file or white, sky,
studio): a factored BRDF in real time, any other source (and the --compare-exact
source) by CPU Monte Carlo to --mc-noise. Point lights are added only where --light
is given. -o OUT.exr, OUT.pfm or OUT.hdr writes the linear radiance (before exposure
and tone mapping) instead of a PNG."""

DEFAULT_LIGHTS = ("dir:-1,1,0.7:3", "dir:1,0.2,0.8:0.6", "dir:0.4,0.6,-1:1.5")
DEFAULT_CAMERA = "auto"
#: the orbit of ``--camera auto``: azimuth, elevation, fov (degrees)
AUTO_VIEW = (20.0, 15.0, 40.0)
#: the largest |coordinate| of a light or camera, and of a light's intensity
MAX_COORDINATE = 1e4
MAX_INTENSITY = 1e6


def register(sub):
    p = sub.add_parser(
        "render", help="render a factor file or any BRDF source on a mesh (PNG)",
        description=DESCRIPTION, epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    one_line_errors(p)
    p.add_argument("source", metavar="FILE_OR_SOURCE",
                   help="factor file, BRDF file, PATH#MEMBER, or MODEL:param=value,...")
    p.add_argument("-o", "--out", "--output", dest="out", required=True, metavar="OUT.png",
                   help="output PNG, or OUT.exr / OUT.pfm / OUT.hdr for linear HDR radiance")
    p.add_argument("--mesh", default="sphere",
                   help=f"mesh file (.obj/.ply/.glb/...), built-in ({', '.join(BUILTIN.choices)}; "
                        "e.g. sphere:res=128), a shared mesh name (venus, stanford-bunny, ...); "
                        "append @N to refine to N triangles (default: sphere)")
    p.add_argument("--size", default="1280x1024", metavar="WxH",
                   help="image size (default 1280x1024; at most 4096x4096 pixels in all)")
    p.add_argument("--light", action="append", metavar="SPEC", help=LIGHT_HELP)
    p.add_argument("--camera", default=DEFAULT_CAMERA, metavar="SPEC", help=CAMERA_HELP)
    p.add_argument("--exposure", default="auto", metavar="auto|X",
                   help="multiplier before the tone map, or 'auto' (default): the 97th percentile of the "
                        "covered pixels' brightest channel is mapped to a display level of about 74%% (188/255)")
    p.add_argument("--tonemap", default="reinhard", choices=["reinhard", "clamp"],
                   help="tone map (default reinhard: x/(1+x))")
    p.add_argument("--texture-format", default=None, choices=["log8", "unorm8", "float16"],
                   help="GPU texture format of factor textures: log8 (8-bit log codes decoded in the "
                        "shader), unorm8 (linear 8-bit) or float16; default: the model's own 8-bit "
                        "storage (log8 for log-interpolated fits, unorm8 for linear ones)")
    p.add_argument("--compare-exact", metavar="SOURCE",
                   help="also render SOURCE with the CPU reference on the same G-buffer and "
                        "write OUT_exact.png, OUT_diff.png and OUT_metrics.json")
    p.add_argument("--hdr", action="store_true",
                   help="also write the linear radiance as OUT.pfm (and OUT_exact.pfm)")
    p.add_argument("--cpu", action="store_true",
                   help="no GPU: CPU reference on the ray-traced sphere (--mesh sphere only)")
    p.add_argument("--env", metavar="FILE|white|sky|studio",
                   help="light by an environment map (equirectangular .hdr/.exr/.pfm, y up) or a built-in; "
                        "options may follow after '?' (sky?rotate=90)")
    p.add_argument("--env-rotate", type=float, default=None, metavar="DEG",
                   help="turn the environment about the up axis (+y) by DEG degrees")
    p.add_argument("--env-intensity", type=float, default=None, metavar="X",
                   help="scale the environment's radiance by X (>= 0)")
    p.add_argument("--env-method", default="auto", metavar="|".join(ENV_METHODS),
                   help="a factored BRDF's real-time environment table: the per-view lobe table, filtered "
                        "importance sampling with its own h densities (fis, slower), or (auto, the default) "
                        "the lobe table unless FIS errs clearly less on a probe environment")
    p.add_argument("--env-rows", type=int, default=DEFAULT_HEIGHT, metavar="N",
                   help=f"rows of the prefiltered environment layers (a power of two, 16..{MAX_HEIGHT}; default "
                        f"{DEFAULT_HEIGHT}, 0.7 degree texels): more keep sharper reflections, at 4x the memory per doubling")
    p.add_argument("--mc-noise", type=float, default=DEFAULT_NOISE, metavar="X",
                   help=f"Monte Carlo references under --env: relative pixel noise to reach (default {DEFAULT_NOISE})")
    p.add_argument("--mc-max-spp", type=int, default=DEFAULT_MAX_SPP, metavar="N",
                   help=f"... and the most samples per pixel (default {DEFAULT_MAX_SPP})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (CPU shading)")
    p.set_defaults(func=run)


# ----------------------------------------------------------------- parsing
def _floats(text: str, n, what: str, limit: float = MAX_COORDINATE):
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        raise SpecError(f"{what}: {text!r} is not a comma-separated list of numbers") from None
    if len(vals) not in ((n,) if isinstance(n, int) else n) or not all(map(math.isfinite, vals)):
        raise SpecError(f"{what}: {text!r} needs {n if isinstance(n, int) else ' or '.join(map(str, n))} "
                        f"finite numbers")
    if any(abs(v) > limit for v in vals):
        raise SpecError(f"{what}: {text!r}: each number must be within ±{limit:g}")
    return vals


def parse_light(text: str):
    """``dir:x,y,z[:rgb]`` / ``point:x,y,z[:rgb]`` -> :class:`~brdfactor.render.scene.Light`."""
    parts = text.strip().split(":")
    kinds = {"dir": "directional", "directional": "directional", "point": "point"}
    if len(parts) not in (2, 3) or parts[0] not in kinds:
        raise SpecError(f"--light {text!r}: expected dir:x,y,z[:r,g,b] or point:x,y,z[:r,g,b]")
    pos = np.array(_floats(parts[1], 3, f"--light {text!r} position"))
    rgb = np.array(_floats(parts[2], (1, 3), f"--light {text!r} intensity", MAX_INTENSITY)) \
        if len(parts) == 3 else 1.0
    if np.any(np.asarray(rgb) < 0):
        raise SpecError(f"--light {text!r}: intensity must be >= 0")
    if kinds[parts[0]] == "directional" and not np.abs(pos).max() > 1e-30:
        raise SpecError(f"--light {text!r}: a direction must not be zero")
    return Light(kinds[parts[0]], pos, np.broadcast_to(rgb, (3,)))


def parse_camera(text: str, width: int, height: int, mesh=None):
    """``auto[:az,el[,fov]]`` (needs *mesh*), orbit ``az,el,dist[,fov]`` or
    ``eye=.. target=.. up=.. fov=..`` -> Camera.

    Without *mesh*, ``auto`` is only checked, and the camera returned is the orbit at
    the same angles and distance 3.2 (the framing needs the mesh)."""
    text = text.strip()
    if text.lower().startswith("auto"):
        return _auto_camera(text, width, height, mesh)
    if "=" in text:
        kw = {}
        for item in text.replace(";", " ").split():
            if "=" not in item:
                raise SpecError(f"--camera {text!r}: {item!r} is not key=value")
            k, v = item.split("=", 1)
            if k in ("eye", "target", "up"):
                kw[k] = np.array(_floats(v, 3, f"--camera {k}"))
            elif k == "fov":
                kw["fov_y"] = _floats(v, 1, "--camera fov")[0]
            else:
                raise SpecError(f"--camera {text!r}: unknown key {k!r} (eye, target, up, fov)")
        cam = Camera(width=width, height=height, **kw)
    else:
        vals = _floats(text, (3, 4), f"--camera {text!r}")
        az, el, dist = np.radians(vals[0]), np.radians(vals[1]), vals[2]
        if not dist > 0:
            raise SpecError(f"--camera {text!r}: the distance must be > 0")
        eye = dist * np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)])
        cam = Camera(eye=eye, width=width, height=height, fov_y=vals[3] if len(vals) == 4 else 40.0)
    return _check_camera(cam, text)


def _check_camera(cam: Camera, text: str) -> Camera:
    """Refuse a degenerate camera; move the far plane out when the eye is far away."""
    if not 0.1 <= cam.fov_y <= 179:
        raise SpecError(f"--camera {text!r}: fov must be within 0.1..179 degrees")
    f = np.asarray(cam.target, float) - np.asarray(cam.eye, float)
    up = np.asarray(cam.up, float)
    up = up / max(np.abs(up).max(), 1e-300)
    if not (np.linalg.norm(f) > 1e-9 and np.abs(up).max() > 0) \
            or np.linalg.norm(np.cross(f, up)) < 1e-9 * np.linalg.norm(f):
        raise SpecError(f"--camera {text!r}: eye equals target, or the view is parallel to up")
    reach = float(np.linalg.norm(cam.eye)) + 2.0  # meshes are within the unit sphere
    if reach > cam.far:
        cam.far = 2.0 * reach
    return cam


def _auto_camera(text: str, width: int, height: int, mesh):
    """``auto`` or ``auto:AZIMUTH,ELEVATION[,FOV]``: :func:`fit_camera` on *mesh*."""
    az, el, fov = AUTO_VIEW
    head, _, rest = text.partition(":")
    if head.lower() != "auto" or (_ and not rest):
        raise SpecError(f"--camera {text!r}: expected auto or auto:AZIMUTH,ELEVATION[,FOV]")
    if rest:
        vals = _floats(rest, (2, 3), f"--camera {text!r}")
        az, el = vals[:2]
        fov = vals[2] if len(vals) == 3 else fov
    if not -90 < el < 90:
        raise SpecError(f"--camera {text!r}: the elevation must be within (-90, 90) degrees")
    if not 0.1 <= fov <= 179:
        raise SpecError(f"--camera {text!r}: fov must be within 0.1..179 degrees")
    if mesh is None:
        return Camera(eye=3.2 * orbit_direction(az, el), width=width, height=height, fov_y=fov)
    return fit_camera(mesh.positions, width, height, azimuth=az, elevation=el, fov_y=fov)


# ----------------------------------------------------------------- rendering
def _renderer(args):
    """The GPU renderer, or None when --cpu or no adapter."""
    if args.cpu:
        return None
    try:
        return (Renderer(texture_format=args.texture_format, env_method=args.env_method, env_rows=args.env_rows)
                if gpu.available() else None)
    except ImportError:
        return None


def _gbuffer(args, renderer, mesh, camera):
    if renderer is not None:
        return renderer.gbuffer(mesh, camera), "GPU G-buffer"
    if args.mesh.split(":")[0].split("@")[0] == "sphere":
        return raytrace_sphere_gbuffer(camera), "ray-traced sphere"
    why = "--cpu was given" if args.cpu else "no WebGPU adapter is available"
    raise InputError(f"mesh {args.mesh!r} needs the GPU G-buffer pass, but {why}; "
                     f"use --mesh sphere for the CPU reference")


@dataclass(frozen=True)
class _Job:
    """The command, parsed and checked: output, scene, sources and the renderer (or None)."""

    out: Path
    size: tuple
    lights: list
    camera: Camera
    source: object
    exact: object
    mesh: object
    renderer: object
    texture_format: str
    exposure: object  # a number, or "auto"
    env: object = None  # the EnvMap of --env, or None


@dataclass(frozen=True)
class _Image:
    """A rendered image: display (sRGB) and linear radiance, coverage, how it was made,
    and the G-buffer it was shaded on (None for the GPU's own render)."""

    srgb: np.ndarray
    hdr: np.ndarray
    mask: np.ndarray
    how: str
    gbuffer: object
    exposure: float


#: the suffixes of -o that make it a linear HDR image
HDR_SUFFIXES = (".exr", ".pfm", ".hdr")


def run(args) -> int:
    job = _job(args)
    t0 = time.perf_counter()
    img = _render_env(args, job) if job.env is not None else _render(args, job)
    dt = time.perf_counter() - t0
    mesh_name = "exact sphere (ray-traced)" if img.gbuffer is not None and job.renderer is None else job.mesh.name
    n_tri = 0 if job.renderer is None else job.mesh.n_triangles
    hdr_out = job.out.suffix.lower() in HDR_SUFFIXES
    outputs = {job.out: ("linear", img.hdr) if hdr_out else ("png", img.srgb)}
    if args.hdr:
        outputs[job.out.with_suffix(".pfm")] = ("hdr", img.hdr)
    metrics = None
    if job.exact is not None:
        metrics = _compare_exact(args, job, img, {"mesh": mesh_name, "triangles": n_tri}, outputs)
    _write_all(outputs)
    w, h = job.size
    tri = f" ({n_tri:,} triangles)" if n_tri else ""
    expo = f"exposure {'auto ' if job.exposure == 'auto' else ''}{img.exposure:.4g}"
    cover = 100.0 * float(np.mean(img.mask))
    print(f"{job.out}: {w}x{h}, {job.source.name} on {mesh_name}{tri}, {img.how}, {expo}, "
          f"{cover:.0f}% of pixels covered, {dt:.2f} s")
    if not img.mask.any():
        print(f"brdfactor render: warning: the mesh covers no pixel; check --camera {args.camera!r}",
              file=sys.stderr)
    if metrics is not None:
        _print_metrics(job.exact.name, metrics, list(outputs)[1:])
    return 0


def _job(args) -> _Job:
    """Parse and check the arguments (cheap checks first); open the sources and the mesh."""
    out = check_output(args.out, "-o", suffixes=(".png",) + HDR_SUFFIXES)
    w, h = parse_size(args.size)
    env = _environment(args)
    lights = [parse_light(s) for s in (args.light or (() if env is not None else DEFAULT_LIGHTS))]
    parse_camera(args.camera, w, h)  # the syntax, before the mesh is built
    exposure = parse_exposure(args.exposure)
    source = open_source(args.source)
    exact = open_source(args.compare_exact) if args.compare_exact else None
    mesh = get_mesh(args.mesh)  # validated even when the sphere is ray-traced
    camera = parse_camera(args.camera, w, h, mesh)
    renderer = _renderer(args)
    tf = args.texture_format or getattr(source, "storage_8bit", "unorm8")
    return _Job(out, (w, h), lights, camera, source, exact, mesh, renderer, tf, exposure, env)


def _environment(args):
    """The EnvMap of ``--env`` (rotated and scaled), or None; checks the Monte Carlo options."""
    if args.env_method not in ENV_METHODS:
        raise SpecError(f"--env-method {args.env_method!r}: valid choices: {', '.join(ENV_METHODS)}")
    check_rows(args.env_rows, "--env-rows")
    if args.env is None:
        if args.env_rotate is not None or args.env_intensity is not None or args.env_rows != DEFAULT_HEIGHT:
            raise SpecError("--env-rotate, --env-intensity and --env-rows need --env")
        return None
    if not (0 < args.mc_noise < 1) or not 2 <= args.mc_max_spp <= 1 << 20:
        raise SpecError("--mc-noise must be within (0, 1) and --mc-max-spp within 2..1048576")
    for name, x in (("--env-rotate", args.env_rotate), ("--env-intensity", args.env_intensity)):
        if x is not None and not math.isfinite(x):
            raise SpecError(f"{name} must be a finite number, got {x}")
    return get_envmap(args.env, rotate=args.env_rotate, intensity=args.env_intensity)


def _render_env(args, job: _Job) -> _Image:
    """Under ``--env``: a factored BRDF in real time on the GPU (or its CPU twin), any other
    source by Monte Carlo on the G-buffer; point lights added. Exposed as :func:`_render`."""
    name = job.env.name or "environment"
    if isinstance(job.source, FactoredBRDF) and job.renderer is not None:
        def draw(e):
            return job.renderer.render(job.mesh, job.source, job.camera, job.lights, exposure=e,
                                       operator=args.tonemap, texture_format=job.texture_format, env=job.env)
        res = draw(1.0 if job.exposure == "auto" else job.exposure)
        e = job.exposure
        if e == "auto":
            e = auto_exposure(res.hdr, res.mask, args.tonemap)
            res = draw(e) if e != 1.0 else res
        return _Image(res.image, res.hdr, res.mask, f"GPU, environment {name}", None, e)
    gb, how = _gbuffer(args, job.renderer, job.mesh, job.camera)
    if isinstance(job.source, FactoredBRDF):
        hdr = shade_environment(gb, job.camera, job.source, prepare_environment(job.env, height=args.env_rows),
                                fit_env_table(job.source, method=args.env_method, rows=args.env_rows),
                                lights=job.lights,
                                quantize=job.texture_format)
        how = f"CPU twin of the real-time shading under {name}, on the {how}"
    else:
        hdr, mc = monte_carlo_image(gb, job.camera, job.env, job.source, lights=job.lights, noise=args.mc_noise,
                                    max_spp=args.mc_max_spp, progress=_progress(args))
        how = f"CPU Monte Carlo under {name} ({mc.spp} spp, noise {mc.noise:.3f}), on the {how}"
    e = auto_exposure(hdr, gb.mask, args.tonemap) if job.exposure == "auto" else job.exposure
    return _Image(tonemap(hdr, e, args.tonemap), hdr, gb.mask, how, gb, e)


def _render(args, job: _Job) -> _Image:
    """A factored BRDF on the GPU; any other source (or no GPU) by the CPU reference.
    ``--exposure auto``: exposed from the image's own radiance (the GPU renders twice)."""
    if isinstance(job.source, FactoredBRDF) and job.renderer is not None:
        def draw(e):
            return job.renderer.render(job.mesh, job.source, job.camera, job.lights, exposure=e,
                                       operator=args.tonemap, texture_format=job.texture_format)
        res = draw(1.0 if job.exposure == "auto" else job.exposure)
        e = job.exposure
        if e == "auto":
            e = auto_exposure(res.hdr, res.mask, args.tonemap)
            res = draw(e) if e != 1.0 else res
        return _Image(res.image, res.hdr, res.mask, "GPU", None, e)
    gb, how = _gbuffer(args, job.renderer, job.mesh, job.camera)
    hdr, _ = shade_gbuffer(gb, job.camera, job.lights, job.source, 1.0, args.tonemap,
                           quantize=job.texture_format, progress=_progress(args))
    e = auto_exposure(hdr, gb.mask, args.tonemap) if job.exposure == "auto" else job.exposure
    return _Image(tonemap(hdr, e, args.tonemap), hdr, gb.mask, f"CPU reference on the {how}", gb, e)


def _compare_exact(args, job: _Job, img: _Image, where: dict, outputs: dict) -> dict:
    """Shade the exact source on the same G-buffer and compare; add the exact image, the
    ꟻLIP map and the metrics to *outputs*. -> the metrics."""
    gb = img.gbuffer if img.gbuffer is not None else _gbuffer(args, job.renderer, job.mesh, job.camera)[0]
    if job.env is not None:  # the exact source under the environment: Monte Carlo
        ex_hdr, mc = monte_carlo_image(gb, job.camera, job.env, job.exact, lights=job.lights, noise=args.mc_noise,
                                       max_spp=args.mc_max_spp, progress=_progress(args))
        ex_srgb = tonemap(ex_hdr, img.exposure, args.tonemap)
        where = {**where, "env": job.env.name, "env_rotate": job.env.rotation, "exact_spp": mc.spp,
                 "exact_noise": mc.noise}
    else:
        ex_hdr, ex_srgb = shade_gbuffer(gb, job.camera, job.lights, job.exact, img.exposure, args.tonemap,
                                        progress=_progress(args))
    test = img.srgb / 255.0 if img.srgb.dtype == np.uint8 else img.srgb
    metrics = compare(ex_srgb, test, ex_hdr, img.hdr, img.mask)
    metrics.update({"source": args.source, "exact": args.compare_exact, **where,
                    "size": list(job.size), "render": img.how,
                    "texture_format": job.texture_format, "exposure": img.exposure,
                    "exposure_mode": "auto" if job.exposure == "auto" else "fixed",
                    "tonemap": args.tonemap, "covered_pixels": int(np.count_nonzero(img.mask))})
    stem = job.out.with_suffix("")
    if job.out.suffix.lower() in HDR_SUFFIXES:
        outputs[Path(f"{stem}_exact{job.out.suffix}")] = ("linear", ex_hdr)
    else:
        outputs[Path(f"{stem}_exact.png")] = ("png", ex_srgb)
    outputs[Path(f"{stem}_diff.png")] = ("png", heatmap(flip(ex_srgb, test)[1], vmax=1.0))
    if args.hdr:
        outputs[Path(f"{stem}_exact.pfm")] = ("hdr", ex_hdr)
    outputs[Path(f"{stem}_metrics.json")] = ("json", metrics)
    return metrics


def _print_metrics(exact_name: str, metrics: dict, written):
    """The comparison's figures and the extra files written."""
    print(f"  vs exact {exact_name}: PSNR {_fmt(metrics['psnr'])} dB "
          f"(covered pixels {_fmt(metrics.get('psnr_masked'))} dB), "
          f"FLIP {metrics['flip']:.4f} (covered {_fmt(metrics.get('flip_masked'), 4)}), "
          f"HDR PSNR {_fmt(metrics.get('psnr_hdr'))} dB")
    for p in written:
        print(f"  wrote {p}")


def _progress(args) -> bool:
    return sys.stderr.isatty() and not getattr(args, "no_progress", False)


def _fmt(x, nd=2):
    if x is None:
        return "n/a"
    return "inf" if x == float("inf") else f"{x:.{nd}f}"


def _write_all(outputs: dict):
    """Write every output (each atomically), after all of them were computed."""
    for path, (kind, data) in outputs.items():
        if kind == "png":
            write_png(path, data)
        elif kind == "hdr":
            write_hdr(path, data)
        elif kind == "linear":
            write_linear_image(path, np.asarray(data, dtype=np.float32))
        else:
            write_text_atomic(path, json.dumps(to_jsonable(data), indent=2) + "\n")
