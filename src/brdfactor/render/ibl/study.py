"""The measurements behind the real-time environment lighting: error against Monte Carlo.

``python -m brdfactor.render.ibl.study -o study.json`` fits each material of
:data:`MATERIALS` (``brdfactor.fit(spec, layout="pqp", resolution=32, lam=0.01,
samples=50000)``), and for each mesh (the sphere, the Venus) and environment writes

* ``realtime_vs_mc``: the GPU's real-time render (default variant) against a Monte Carlo
  reference of the *same factored model* (:func:`~.compare.monte_carlo_image`);
* ``variants``: the same for the CPU twins of the other variants (1/4 taps, SH or layer
  diffuse, no key lights) and for the environment as 64 / 256 median-cut lights with the
  exact per-light loop (the "many lights" approach);
* ``factored_vs_exact_env``: Monte Carlo of the factored model against Monte Carlo of the
  exact BRDF, and ``factored_vs_exact_points``: the same two under the render command's
  three default lights (CPU reference, no noise);
* ``gpu_vs_cpu``: the GPU render against its CPU twin.

Figures are PSNR (dB) and ꟻLIP of the tone-mapped images, both exposed from the reference
(:func:`~.compare.image_figures`, with the reference noise's own ceiling).
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

import brdfactor

from ..._io import write_text_atomic
from ..._json import to_jsonable
from ..meshes import get_mesh
from ..reference import shade_gbuffer
from ..renderer import Renderer
from ..scene import Light, fit_camera
from .compare import image_figures, monte_carlo_image
from .lights import median_cut
from .lobefit import fit_view_table
from .realtime import prepare_environment, shade_environment

#: name -> source spec (paths under the shared data folder)
MATERIALS = {"satin": "satin", "phenolic": "merl-nbrdf/specular-red-phenolic.h5",
             "aluminium": "merl-nbrdf/aluminium.h5", "malachite": "rgl/cc_green_malachite_rgb.bsdf"}
ENVIRONMENTS = ("sky", "envmaps/venice_sunset_1k.hdr")
MESHES = {"sphere": "sphere:res=64", "venus": "venus@90000"}
#: the render command's default lights (direction toward the light, irradiance)
POINT_LIGHTS = (((-1, 1, 0.7), 3.0), ((1, 0.2, 0.8), 0.6), ((0.4, 0.6, -1), 1.5))


def _shared(spec: str) -> str:
    root = os.environ.get("BRDFACTOR_SHARED_DATA", "../shared/data")
    return spec if "/" not in spec else os.path.join(root, spec)


def fit(spec: str):
    """The factored model of the study: pqp, 32² parabolic maps, λ = 0.01, 50 000 samples."""
    return brdfactor.fit(spec, layout="pqp", resolution=32, lam=0.01, samples=50000, validation=0, progress=False)


def _variants(gb, cam, fac, env, ref, mask, stderr) -> dict:
    """CPU twins of the other real-time variants, and median-cut lights, against *ref*."""
    out = {}
    lit = {True: prepare_environment(env), False: prepare_environment(env, key_lights=False)}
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


def study_case(renderer, fac, exact, mesh, env: str, *, size: int = 96, noise: float = 0.02,
               max_spp: int = 8192) -> dict:
    """Every figure of one (material, mesh, environment) (module docstring)."""
    cam = fit_camera(mesh.positions, size, size, azimuth=20.0, elevation=15.0)
    gb = renderer.gbuffer(mesh, cam)
    t0 = time.perf_counter()
    rt = renderer.render(mesh, fac, cam, [], env=env).hdr
    t_rt = time.perf_counter() - t0
    table = renderer.env_binder().table(fac)[0]
    twin = shade_environment(gb, cam, fac, renderer.lighting(env), table, quantize=fac.storage_8bit)
    mc_fac, r_fac = monte_carlo_image(gb, cam, env, fac, noise=noise, max_spp=max_spp)
    mc_ex, r_ex = monte_carlo_image(gb, cam, env, exact, noise=noise, max_spp=max_spp)
    lights = [Light("directional", d, [e] * 3) for d, e in POINT_LIGHTS]
    pl_fac, pl_ex = (shade_gbuffer(gb, cam, lights, s)[0] for s in (fac, exact))
    m = np.asarray(gb.mask, dtype=bool)
    return {"pixels": int(m.sum()), "realtime_seconds_first_frame": t_rt,
            "table": {"taps": table.taps, "planar": table.planar, "eccentricity": table.eccentricity},
            "mc_spp": [int(r_fac.spp), int(r_ex.spp)], "mc_noise": [r_fac.noise, r_ex.noise],
            "realtime_vs_mc": image_figures(mc_fac, rt, m, stderr=r_fac.stderr),
            "gpu_vs_cpu": image_figures(twin, rt, m),
            "factored_vs_exact_env": image_figures(mc_ex, mc_fac, m, stderr=r_ex.stderr),
            "factored_vs_exact_points": image_figures(pl_ex, pl_fac, m),
            "variants": _variants(gb, cam, fac, env, mc_fac, m, r_fac.stderr)}


def run(out: str, materials=None, envs=ENVIRONMENTS, meshes=None, **options) -> dict:
    """The whole study, written to *out* (JSON) after every case."""
    renderer = Renderer(hdr_format="rgba32float")
    result = {"options": options, "cases": {}}
    for name in materials or list(MATERIALS):
        exact = brdfactor.open_source(_shared(MATERIALS[name]))
        fac = fit(_shared(MATERIALS[name]))
        for mesh_name in meshes or list(MESHES):
            mesh = get_mesh(MESHES[mesh_name])
            for env in envs:
                key = f"{name}/{mesh_name}/{os.path.basename(env)}"
                t0 = time.perf_counter()
                case = study_case(renderer, fac, exact, mesh, _shared(env), **options)
                case["seconds"] = time.perf_counter() - t0
                result["cases"][key] = case
                print(key, {k: round(case[k]["psnr"], 2) for k in ("realtime_vs_mc", "factored_vs_exact_env",
                                                                   "factored_vs_exact_points", "gpu_vs_cpu")},
                      flush=True)
                write_text_atomic(out, json.dumps(to_jsonable(result), indent=1) + "\n")
    return result


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m brdfactor.render.ibl.study", description=__doc__.split("\n\n")[0])
    p.add_argument("-o", "--out", default="ibl-study.json")
    p.add_argument("--materials", default=",".join(MATERIALS))
    p.add_argument("--meshes", default=",".join(MESHES))
    p.add_argument("--envs", default=",".join(ENVIRONMENTS))
    p.add_argument("--size", type=int, default=96)
    p.add_argument("--noise", type=float, default=0.02)
    p.add_argument("--max-spp", type=int, default=8192)
    a = p.parse_args(argv)
    run(a.out, a.materials.split(","), a.envs.split(","), a.meshes.split(","), size=a.size, noise=a.noise,
        max_spp=a.max_spp)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
