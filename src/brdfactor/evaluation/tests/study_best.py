"""The study that chose brdfactor 0.2's ``best`` settings, before ``fit --auto`` (run by hand,
not collected by pytest; its figures are :data:`brdfactor.evaluation.methods.BEST_EVIDENCE`):

    OMP_NUM_THREADS=1 .venv/bin/python -m brdfactor.evaluation.tests.study_best [dense|scattered] [SOURCE...]

Each candidate changes the paper's settings (linear interpolation, unorm8 storage) at
the same 2048 texels (fast solver: the same solution as QMR); the ``log`` candidates
switch to log interpolation (log8 storage). The ``best`` row is today's
``methods.BEST_OPTIONS``, i.e. ``fit --auto`` within the default budget (its own candidates
and their held-out errors are in each model's ``meta["auto"]``), so the rows place the
0.2 choices beside it. ``dense``: an analytic anisotropic GGX, MERL-like materials
(Neural-BRDF) and RGL materials, 50 000 fit pairs, 20 000 validation pairs. ``scattered``:
three CURET samples, 5-fold held-out. Prints one JSON line per (source, candidate) with the
8-bit (each model's own storage) and float validation rel RMS, log RMSE and the sphere PSNR.
"""
import json
import sys
import time

from brdfactor.evaluation.evaluate import fit_and_evaluate
from brdfactor.evaluation.methods import BEST_OPTIONS, Method

BASE = {"layout": "pqp", "map": "parabolic", "resolution": 32, "lam": 0.1, "solver": "fast",
        "weights": "uniform", "interpolation": "linear"}
DENSE = {
    "paper(fast)": {},
    "log": {"interpolation": "log"},
    "log+hd": {"interpolation": "log", "layout": "hd"},
    "best": {k: v for k, v in BEST_OPTIONS.items() if k not in BASE or BASE[k] != v},
    "hd": {"layout": "hd"},
    "concentric": {"map": "concentric"},
    "cosine": {"weights": "cosine"},
    "refine=2": {"refine": 2},
    "refine=2+cosine": {"refine": 2, "weights": "cosine"},
    "concentric+refine=2": {"map": "concentric", "refine": 2},
    "concentric+refine=2+cosine": {"map": "concentric", "refine": 2, "weights": "cosine"},
}
SCATTERED = {
    "paper(fast)": {},
    "lam=auto": {"lam": "auto"},
    "log+lam=auto": {"lam": "auto", "interpolation": "log"},
    "refine=2": {"refine": 2},
    "concentric+refine=2": {"map": "concentric", "refine": 2},
    "auto+refine=2": {"lam": "auto", "refine": 2},
    "auto+concentric+refine=2": {"lam": "auto", "map": "concentric", "refine": 2},
    "auto+concentric+refine=2+cosine": {"lam": "auto", "map": "concentric", "refine": 2, "weights": "cosine"},
}
D = "/work/shared/data"
SOURCES = {"dense": ["ggx-aniso"] + [f"{D}/merl-nbrdf/{n}.h5" for n in (
                       "gold-paint", "blue-fabric", "chrome", "brass", "black-phenolic", "specular-red-phenolic")]
           + [f"{D}/rgl/{n}_rgb.bsdf" for n in ("chm_mint", "aurora_white", "irid_flake_paint1_fine")],
           "scattered": [f"{D}/curet/abrdf.dat#{n}" for n in (5, 12, 30)]}

if __name__ == "__main__":
    which = sys.argv[1:2] or ["dense", "scattered"]
    only = sys.argv[2:]  # optional substrings of the sources to run
    for kind in which:
        cands = DENSE if kind == "dense" else SCATTERED
        for src in SOURCES[kind]:
            if only and not any(o in src for o in only):
                continue
            for name, opts in cands.items():
                m = Method(name, name, "homomorphic", {**BASE, **opts})
                t = time.perf_counter()
                r, _ = fit_and_evaluate(src, m, validation=20000, image_size=64, samples=50_000)
                row = {"source": src.split("/")[-1], "candidate": name, "rel_rms": round(r["rel_rms"], 4),
                       "log_rmse": round(r["log_rmse"], 4), "rel_rms_float": round(r["rel_rms_float"], 4),
                       "log_rmse_float": round(r["log_rmse_float"], 4),
                       "psnr_sphere": round(r["psnr_sphere"], 2), "time_s": round(time.perf_counter() - t, 1)}
                print(json.dumps(row), flush=True)
