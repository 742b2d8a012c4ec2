"""``brdfactor bench render``: frame rate of factored vs. Lambertian vs. tabulated shading.

The 2001 paper renders its factored BRDFs at 76 fps against 123 fps for plain
Lambertian shading on a GeForce 3 (ratio 0.62). This bench renders the same mesh
(default: the Venus scan refined to ~90,000 triangles, ``venus@90000``) at 1280×1024
with 1, 4 and 8 directional lights and times each frame (record + submit + wait
until the GPU is done, :meth:`brdfactor.render.renderer.Renderer.time_frames`) for

=============  =================================================================
factored       a pqp factorization, 32×32 parabolic textures (``--factors FILE``
               for a real one), 8-bit log8 textures (``--texture-format``): 2
               bilinear lookups per light (p(ωo) once per pixel)
factored_unorm8 the same texels as a linear model in ``unorm8`` textures (no decode),
               timed too when the format is not already unorm8
lambert        plain Lambertian shading, no lookup: the baseline
tabulated      the same BRDF tabulated at MERL resolution (90×90×180 RGB,
               rgba16float 3-D texture, trilinear in Rusinkiewicz coordinates)
=============  =================================================================

and reports the median fps, the ratio factored/Lambertian (target ≥ 0.8 with 4
lights) and the storage of each representation. The modes alternate frame by frame,
so that other load on the machine affects them alike. ``--frames`` and ``--size``
give quick smoke runs.

Under an environment (``--env``, default ``sky``; ``--no-env`` skips it) it also times,
with no other light than the environment's key lights (:mod:`brdfactor.render.ibl`):

===============  ===========================================================
env_factored     the factored BRDF, its per-view lobe table and the prefiltered
                 layers (:mod:`brdfactor.render.ibl.realtime`), the default variant
env_ggx          a split-sum GGX (:mod:`brdfactor.render.ibl.ggx`): the standard engine path
env_lambert      Lambertian shading with nine SH coefficients of irradiance
===============  ===========================================================

(``--env-variants`` adds the other variants: 1 or 4 taps, diffuse from the n = 1 layer or
SH, and the environment as 64 median-cut lights) and the bytes of every table each uses;
target ``fps_env_factored >= 0.8 fps_env_ggx``.
"""
from __future__ import annotations

import numpy as np

from ..cli._options import parse_size
from ..errors import BRDFactorError, InputError
from ..factor.model import FactoredBRDF
from ..registry import open_source
from ..render.gpu import adapter_summary
from ..render.ibl.ggx import GGXMaterial
from ..render.ibl.prefilter import DEFAULT_HEIGHT
from ..render.ibl.realtime import check_rows
from ..render.ibl.lights import median_cut
from ..render.materials import LambertMaterial, tabulate
from ..render.meshes import get_mesh
from ..render.renderer import Renderer
from ..render.scene import Camera, Light

NAME = "render"
HELP = "real-time frame rate: factored vs. Lambertian vs. tabulated BRDF shading"
EXAMPLES = """\
examples:
  brdfactor bench render -o bench-render.json      # venus@90000, 1280x1024, 1/4/8 lights
  brdfactor bench render --mesh knot@90000 --lights 4 --frames 30
  brdfactor bench render --size 640x512 --frames 5 --no-tabulated   # a quick smoke run
"""
#: bounds of --frames and of each light count
MAX_FRAMES = 10_000
MAX_LIGHTS = 64

PAPER = {"fps_factored": 76.0, "fps_lambert": 123.0, "ratio": 76.0 / 123.0, "gpu": "GeForce 3"}
TARGET_RATIO = 0.8
#: fps_env_factored / fps_env_ggx at least this
TARGET_ENV_RATIO = 0.8
DEFAULT_MESH = "venus@90000"
FALLBACK_MESH = "knot@90000"  # when the shared Venus scan is absent


def add_arguments(p):
    p.add_argument("--size", default="1280x1024", metavar="WxH", help="image size (default 1280x1024)")
    p.add_argument("--frames", type=int, default=60,
                   help=f"timed frames per mode and light count (default 60, at most {MAX_FRAMES:,})")
    p.add_argument("--mesh", default=DEFAULT_MESH,
                   help="mesh spec (default venus@90000: the shared Venus refined to 90k triangles; "
                        "'knot@90000' needs no shared data)")
    p.add_argument("--lights", default="1,4,8", help="comma-separated light counts (default 1,4,8)")
    p.add_argument("--factors", metavar="FILE", help="factor file to render (default: planted pqp 32x32)")
    p.add_argument("--texture-format", choices=["log8", "unorm8", "float16"], default="log8",
                   help="factor texture format (default log8, the renderer's default)")
    p.add_argument("--no-tabulated", action="store_true", help="skip the tabulated mode (saves tabulating)")
    p.add_argument("--env", default="sky", metavar="FILE|white|sky|studio",
                   help="environment of the env_* modes (default sky: its sun is one key light)")
    p.add_argument("--no-env", action="store_true", help="skip the environment-lit modes")
    p.add_argument("--env-rows", type=int, default=DEFAULT_HEIGHT, metavar="N",
                   help=f"rows of the prefiltered environment layers (default {DEFAULT_HEIGHT})")
    p.add_argument("--env-variants", action="store_true",
                   help="also time the other environment variants (taps, diffuse, median-cut lights)")


def planted_pqp(res: int = 32):
    """A smooth anisotropic pqp factorization with ``res``×``res`` parabolic textures
    (log interpolation, as brdfactor's fits: rendered from log8 textures)."""
    y, x = np.mgrid[0:res, 0:res] / (res - 1)
    r2 = ((x - 0.5) ** 2 + (y - 0.5) ** 2)[..., None]
    p = 0.35 + 0.65 * np.exp(-1.5 * r2) * np.array([1.0, 0.85, 0.7])
    q = 0.05 + 0.95 * np.exp(-25.0 * ((x - 0.5) ** 2 + 0.3 * (y - 0.5) ** 2))[..., None] * np.array([1.0, 0.95, 0.9])
    return FactoredBRDF([p, q], [0.9, 0.8, 0.7], "pqp", "parabolic", name="planted-pqp-32",
                        interpolation="log")


def ring_lights(n: int):
    """``n`` directional lights on a cone around the view axis, total irradiance 3."""
    out = []
    for k in range(n):
        a = 2 * np.pi * (k + 0.25) / n
        out.append(Light("directional", [np.cos(a), 0.6 + 0.4 * np.sin(a), 1.0], [3.0 / n] * 3))
    return out


def run(args) -> dict:
    w, h = parse_size(args.size, minimum=16)
    counts = _light_counts(args)
    fac = _factors(args.factors)
    mesh = _mesh(args.mesh)
    lo, hi = mesh.bounds()
    centre = (lo + hi) / 2
    radius = float(np.linalg.norm(hi - lo) / 2)
    cam = Camera(eye=centre + np.array([0.0, 0.1, 2.9]) * radius, target=centre, fov_y=40.0, width=w, height=h)
    fac.check_format(args.texture_format)
    materials, formats = _modes(fac, args.texture_format, not args.no_tabulated)
    r = Renderer(texture_format=args.texture_format, env_rows=args.env_rows)
    coverage = float(r.render(mesh, materials["lambert"], cam, ring_lights(1)).mask.mean())
    rows = [_time_lights(r, mesh, cam, n, materials, formats, args.frames) for n in counts]
    result = {
        "adapter": adapter_summary(), "size": [w, h], "mesh": mesh.name, "triangles": mesh.n_triangles,
        "coverage": coverage, "frames": args.frames, "texture_format": args.texture_format,
        "modes": {m: formats.get(m, "-") for m in materials},
        "factored": {"name": fac.name, "layout": fac.layout.name,
                     "resolutions": [list(t.shape[:2]) for t in fac.textures]},
        "results": rows, "storage_bytes": _storage(fac, materials, args.texture_format), "paper": PAPER,
        "target_ratio_4_lights": TARGET_RATIO,
    }
    for m in materials:
        result[f"fps_{m}"] = {str(row["lights"]): row[f"fps_{m}"] for row in rows}
    for key in ("ratio_factored_lambert", "ratio_factored_unorm8_lambert"):
        if key in rows[0]:
            result[key] = {str(row["lights"]): row[key] for row in rows}
    if not args.no_env:
        result.update(_time_env(r, mesh, cam, fac, args))
    _print(result, materials)
    return result


def _env_modes(r, fac, env: str, variants: bool) -> dict:
    """The environment-lit modes: name -> (renderer, material, point lights, environment)."""
    lighting = r.lighting(env)
    modes = {"env_factored": (r, fac, [], lighting), "env_ggx": (r, GGXMaterial(), [], lighting),
             "env_lambert": (r, LambertMaterial([0.8, 0.8, 0.8]), [], lighting)}
    if variants:
        for taps in (1, 4):
            for diffuse in ("layer", "sh"):
                rv = Renderer(texture_format=r.texture_format, device=r.device, env_taps=taps, env_diffuse=diffuse,
                              env_rows=r.env_rows)
                modes[f"env_factored_taps{taps}_{diffuse}"] = (rv, fac, [], lighting)
        fis = Renderer(texture_format=r.texture_format, device=r.device, env_method="fis", env_rows=r.env_rows)
        modes["env_factored_fis"] = (fis, fac, [], lighting)
        modes["env_factored_lights64"] = (r, fac, median_cut(env, 64), None)
    return modes


def _time_env(r, mesh, cam, fac, args) -> dict:
    """fps of the environment-lit modes (alternating frame by frame) and their tables' bytes."""
    modes = _env_modes(r, fac, args.env, args.env_variants)
    for rr, mat, lights, env in modes.values():  # warm-up: tables, pipelines, uploads
        rr.time_frames(mesh, mat, cam, lights, frames=1, warmup=1, env=env)
    times = {m: [] for m in modes}
    for _ in range(args.frames):
        for m, (rr, mat, lights, env) in modes.items():
            times[m].extend(rr.time_frames(mesh, mat, cam, lights, frames=1, warmup=0, env=env))
    out = {f"fps_{m}": float(1.0 / np.median(t)) for m, t in times.items()}
    out.update({f"ms_{m}_median": float(1e3 * np.median(t)) for m, t in times.items()})
    lighting = r.lighting(args.env)
    binder = r.env_binder()
    out["env"] = {"spec": args.env, "rows": r.env_rows, "name": lighting.name, "key_lights": len(lighting.sources),
                  "layers": list(lighting.stack.shape[:3]), "factored_variant": list(binder.variant(fac)),
                  "target_ratio": TARGET_ENV_RATIO}
    out["env_storage_bytes"] = {m: binder.nbytes(mat, lighting) for m, (_, mat, _, env) in modes.items()
                                if env is not None and m in ("env_factored", "env_ggx", "env_lambert")}
    out["ratio_env_factored_ggx"] = out["fps_env_factored"] / out["fps_env_ggx"]
    return out


def _light_counts(args) -> list:
    """Check ``--frames`` and ``--env-rows``, and parse ``--lights`` (comma-separated counts, each >= 1)."""
    if not 1 <= args.frames <= MAX_FRAMES:
        raise InputError(f"--frames must be within 1..{MAX_FRAMES:,}, got {args.frames}")
    check_rows(args.env_rows, "--env-rows")
    try:
        counts = [int(c) for c in args.lights.split(",") if c.strip()]
    except ValueError:
        raise InputError(f"--lights {args.lights!r}: expected comma-separated integers") from None
    if not counts or min(counts) < 1 or max(counts) > MAX_LIGHTS or len(counts) > 16:
        raise InputError(f"--lights {args.lights!r}: up to 16 light counts, each within 1..{MAX_LIGHTS}")
    return counts


def _factors(path):
    """The factored BRDF of ``--factors``, or :func:`planted_pqp` when none is given."""
    if not path:
        return planted_pqp(32)
    fac = open_source(path)
    if not isinstance(fac, FactoredBRDF):
        raise InputError(f"--factors {path}: not a factored BRDF ({type(fac).__name__})")
    return fac


def _mesh(spec):
    """The mesh *spec*; the procedural :data:`FALLBACK_MESH` when the default one is absent."""
    try:
        return get_mesh(spec)
    except BRDFactorError as exc:
        if spec != DEFAULT_MESH:
            raise
        print(f"note: {exc}; using the procedural {FALLBACK_MESH} instead")
        return get_mesh(FALLBACK_MESH)


def _modes(fac, texture_format: str, tabulated: bool) -> tuple:
    """The timed materials (factored, its unorm8 twin, lambert, tabulated) and the texture
    format of each factored one. -> ``(materials, formats)``."""
    materials = {"factored": fac, "lambert": LambertMaterial([0.8, 0.8, 0.8])}
    formats = {"factored": texture_format}
    if texture_format != "unorm8":  # the linear 8-bit twin (same texels): the cost of decoding
        materials["factored_unorm8"] = FactoredBRDF(fac.textures, fac.alphas, fac.layout, fac.maps,
                                                    name=f"{fac.name} (linear)", interpolation="linear",
                                                    kd=fac.kd)
        formats["factored_unorm8"] = "unorm8"
    if tabulated:
        materials["tabulated"] = tabulate(fac)
    return materials, formats


def _time_lights(r, mesh, cam, n: int, materials: dict, formats: dict, frames: int) -> dict:
    """fps and frame times of every mode under *n* lights, the modes alternating frame by
    frame (load on the machine hits them alike); ratios to Lambertian."""
    lights = ring_lights(n)
    times = {m: [] for m in materials}
    for m, mat in materials.items():  # warm-up: pipelines, uploads
        r.time_frames(mesh, mat, cam, lights, frames=1, warmup=1, texture_format=formats.get(m))
    block, done = 1, 0
    while done < frames:
        k = min(block, frames - done)
        for m, mat in materials.items():
            times[m].extend(r.time_frames(mesh, mat, cam, lights, frames=k, warmup=0,
                                          texture_format=formats.get(m)))
        done += k
    row = {"lights": n}
    for m in materials:
        t = np.asarray(times[m])
        row[f"fps_{m}"] = float(1.0 / np.median(t))
        row[f"ms_{m}_median"] = float(1e3 * np.median(t))
        row[f"ms_{m}_p90"] = float(1e3 * np.percentile(t, 90))
    row["ratio_factored_lambert"] = row["fps_factored"] / row["fps_lambert"]
    if "factored_unorm8" in materials:
        row["ratio_factored_unorm8_lambert"] = row["fps_factored_unorm8"] / row["fps_lambert"]
    if "tabulated" in materials:
        row["ratio_tabulated_lambert"] = row["fps_tabulated"] / row["fps_lambert"]
    return row


def _storage(fac, materials: dict, texture_format: str) -> dict:
    """Bytes of each representation as the GPU holds it."""
    bits = 16 if texture_format == "float16" else 8
    storage = {"factored": fac.storage_bytes(bits, encoding=texture_format),
               "lambert": materials["lambert"].storage_bytes()}
    if "factored_unorm8" in materials:
        storage["factored_unorm8"] = materials["factored_unorm8"].storage_bytes(8)
    if "tabulated" in materials:
        storage["tabulated"] = materials["tabulated"].storage_bytes(16)
    return storage


def _print(res, materials):
    w, h = res["size"]
    print(f"render bench on {res['adapter']}: {w}x{h}, {res['mesh']} ({res['triangles']:,} triangles, "
          f"{100 * res['coverage']:.0f}% of pixels), median of {res['frames']} frames; "
          f"factored textures {res['texture_format']}")
    ratios = [k for k in ("factored", "factored_unorm8", "tabulated") if k in materials]
    head = f"{'lights':>6} " + " ".join(f"{'fps ' + m:>20}" for m in materials) + \
        "".join(f" {m + '/lambert':>24}" for m in ratios)
    print(head)
    for row in res["results"]:
        line = f"{row['lights']:>6} " + " ".join(f"{row['fps_' + m]:>20.2f}" for m in materials) + \
            "".join(f" {row['fps_' + m] / row['fps_lambert']:>24.2f}" for m in ratios)
        print(line)
    p = res["paper"]
    print(f"paper ({p['gpu']}): factored {p['fps_factored']:.0f} fps / Lambertian {p['fps_lambert']:.0f} fps "
          f"= {p['ratio']:.2f}; target here >= {TARGET_RATIO} with 4 lights")
    print("storage: " + ", ".join(f"{m} {_bytes(b)}" for m, b in res["storage_bytes"].items()))
    if "env" in res:
        env = res["env"]
        print(f"environment {env['name']} ({env['key_lights']} key lights; factored variant "
              f"{'/'.join(map(str, env['factored_variant']))}):")
        for k in sorted(k for k in res if k.startswith("fps_env_")):
            print(f"  {k[4:]:>30} {res[k]:8.2f} fps")
        print(f"  env_factored / env_ggx = {res['ratio_env_factored_ggx']:.2f} (target >= {TARGET_ENV_RATIO})")
        for m, tables in res["env_storage_bytes"].items():
            print(f"  {m} tables: " + ", ".join(f"{k} {_bytes(b)}" for k, b in tables.items()))


def _bytes(n: int) -> str:
    for unit, k in (("MB", 1 << 20), ("KB", 1 << 10)):
        if n >= k:
            return f"{n / k:.1f} {unit}"
    return f"{n} B"
