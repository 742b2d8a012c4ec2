"""Shared test support: tolerances (kept in one place), the shared data folder and
the skip policy.

Tests that need ``../shared/data`` call :func:`shared_path`; tests that need something
else that may be absent (a program, an adapter, an optional package) call
:func:`unavailable`. Both skip, except when ``BRDFACTOR_REQUIRE_SHARED=1`` (set by CI,
:func:`required`), where they fail the test instead. In CI every other skip fails as
well (test-level and module-level, e.g. ``pytest.importorskip``: the hooks in
``brdfactor/conftest.py``) unless its reason matches one of :data:`EXPECTED_SKIPS`.
"""
from __future__ import annotations

import contextlib
import os
import re
import shutil
import subprocess
from pathlib import Path

#: environment variable that turns skips into failures (CI)
REQUIRE_ENV = "BRDFACTOR_REQUIRE_SHARED"

#: reasons (regular expressions, ``re.search``) of skips that are expected even in CI:
#: they follow from what is tested, not from what is installed
EXPECTED_SKIPS = (
    r"does not claim reciprocity",  # models/tests/test_properties.py: reciprocity only where claimed
)

#: relative tolerances used across the test suite
TOL = {
    "roundtrip": 1e-12,        # exact conversions (maps, Rusinkiewicz, save/load)
    "direction": 1e-9,         # direction conversions
    "albedo_quad": 2e-3,       # quadrature error of directional_albedo at default resolution
    "energy_slack": 1e-2,      # albedo <= 1 + slack (quadrature noise)
    "reciprocity": 1e-10,      # f(wi, wo) vs f(wo, wi) for reciprocal analytic models
    "mitsuba": 2e-3,           # RGL reader vs Mitsuba 3 (float32 arithmetic there)
    "rgl_samples": 1e-9,       # RGL eval at its native sample points vs the tabulated value
    "warp_roundtrip": 1e-5,    # Marginal2D invert(sample(u)) vs u (near-constant cells are linearised)
    "nbrdf": 1e-5,             # Neural-BRDF vs direct network evaluation
    "merl_write_read": 1e-12,  # MERL write -> read (doubles)
    "merl_cell_weights": 1e-3,  # MERL cell measures over above-horizon centres vs 4*pi^2
    "scattered_interp": 1e-12,  # scattered interpolant at its own samples / swapped pairs
    "mc_mean": 5e-3,           # Monte Carlo means of smooth integrands over 4e5 pairs (relative; ~5 sigma)
    "planted_fit": 1e-3,       # relative RMS of recovering planted factors
    "dark_region_share": 0.4,  # share of a dark region's zeros voted dark, 30,000 uniform pairs (the rest at its rim; measured 0.48)
    "dark_share": 25.0,        # red/green of a fit in a highlight whose red zeros are fitted dark, in DARK_REL (measured 16.7 at 16², λ default)
    "dark_vs_mask": 5.0,       # ... and how much lower than the masked fit's there (measured 7.0)
    "planted_sum": 5e-3,       # log RMSE of recovering a planted kd + sum of products (LM from the residual start)
    "lm_gradient": 1e-6,       # sumfit normal-equation gradient vs central differences (relative to its largest)
    "lookup_exact": 1e-12,     # FactoredBRDF.eval vs an independent GPU-lookup reimplementation (relative)
    "cv_exact": 1e-3,          # pooled held-out rel RMS when the data lie in the model class
    "cv_exact_max": 5e-2,      # ... and its largest held-out relative error (sparse rim texels; a misaligned
                               # prediction is off by O(1))
    "validation_agree": 0.1,   # a reported validation error vs an independent recomputation (relative)
    "beat_constant": 0.75,     # a fit's error must be below this x the best constant predictor's
    "solver_agree": 1e-4,      # solvers reach the same solution
    "gpu_cpu_psnr": 45.0,      # dB: GPU render vs CPU shading of the same G-buffer
    "gpu_lookup_unorm8": 1 / 255,  # abs error of one rgba8unorm bilinear lookup (lavapipe filters in 8 bits)
    "gpu_lookup_log8": 1 / 255,  # abs error of one filtered log8 code in [0, 1] (as unorm8)
    "gpu_lookup_float16": 1 / 512,  # abs error of one rgba16float lookup (GPUs weight with 8 fractional bits)
    "shader_map_twin": 1e-5,   # abs (s, t): a map's WGSL/GLSL twin on the GPU vs forward (float32; lavapipe's
                               # atan2 — Vulkan allows atan 4096 ulp, a hardware driver may need more)
    "shader_projection_twin": 2e-6,  # abs: h and d computed by the generated shader vs project (float32)
    "gpu_lambert_psnr": 58.0,  # dB: factored Lambertian / tabulated constant vs analytic Lambertian image
                               # (lavapipe: 61.6; an 8-bit image of a 1 % albedo error scores 56.4, 0.5 %: 59.6)
    "gpu_lambert_albedo": 1e-2,  # the albedo error gpu_lambert_psnr must reject (checked in the test)
    "gpu_tabulated_psnr": 40.0,  # dB: 45x45x8 Rusinkiewicz table of a smooth isotropic BRDF vs the BRDF
    "mesh_frame": 1e-5,        # float32 mesh frames: | |n| - 1 |, | |t| - 1 |, |t . n|
    "uv_tangent": 2.0,         # UV sphere: 1 - t_Lengyel . t_analytic <= this / res^2 (off the poles)
    "cpu_shading": 1e-12,      # CPU reference vs closed-form / equivalent-source shading (relative)
    "baseline_planted": 1e-6,  # separable baselines: relative RMS recovering a planted separable BRDF
    "ggx_planted": 1e-6,       # ggx1/ggx2 fits (baselines/ngan2005): relative error of recovered planted parameters
    "ggx_jacobian": 1e-6,      # ngan2005 analytic Jacobian vs central differences (relative to its largest entry)
    "model_exact": 1e-12,      # analytic model vs its closed form / an equivalent model (relative)
    "model_normalisation": 1e-5,  # adaptive quadrature of a model's normalisation integral (D, sheen)
    "model_masking": 3e-4,     # Smith masking normalisation on a fixed 1500x720 grid (kinked integrand)
    "satin_brute": 1e-3,       # satin (tables + Gauss-Legendre) vs brute-force ray-cast quadrature
    "satin_table": 5e-4,       # satin antiderivative table vs adaptive quadrature (of full scale)
    "satin_flat_limit": 2e-3,  # satin with d = 0.01 vs the flat modified Phong it tends to
    "albedo_fine": 2e-4,       # directional_albedo with n_theta >= 2048 at normal incidence (smooth lobes)
    "envmap_furnace": 5e-5,    # texel quadrature of a white 256x512 map's irradiance vs pi, any normal
                               # (measured 1.9e-5; the error falls as 1.2/H^2: H = 64 gives 3e-4)
    "envmap_rotation": 1e-9,   # EnvMap.rotated(phi).radiance(w) vs radiance(R(-phi) w) (float64 lookups)
    "envmap_reference": 1e-6,  # shared .hdr maps: our reader's pixel means vs OpenCV 5.1's (rgbe.c), relative
                               # (the pixels were bit-identical when recorded; float64 sums differ in order)
    # real-time environment lighting (render/ibl/realtime.py, lobes.py, prefilter.py, sh.py, lights.py)
    "env_exact": 1e-9,         # float64 identities: white stays white through the prefilter, power kept by
                               # key-light extraction and median cut, env rotation = rotated scene (CPU twin)
    "env_power": 1e-6,         # key-light extraction: residual + lights vs the map's power (float32 pixels)
    "env_sh_band2": 1e-4,      # SH9 irradiance of a band <= 2 environment vs EnvMap.irradiance (relative): two
                               # quadratures of texel-centre samples, both O(1/H^2) (measured 3e-5 at H = 128)
    "env_furnace_gpu": 2e-3,   # white env on the GPU: radiance vs the albedo (float16 tables and target)
    "env_albedo": 1e-2,        # the lobe table's directional albedo vs a fine quadrature of the model (relative)
    "env_realtime_mc_psnr": 35.0,  # dB: real-time vs Monte Carlo of the same factored model (the target)
    "sampler_weight_max": 50.0,  # largest f cos / pdf of the factored sampler over its mean (a sharp polar_sqrt
                                 # lobe, 200k samples: measured 7; 4.7e4 when the pdf vanished at the pole)
    "env_fis_albedo": 1e-2,    # FIS taps under a white environment vs a fine quadrature of the albedo, 256 taps
                               # (measured 0.2 %: float16 weights and log2 solid angles, 32² tabulation)
    "env_fis_albedo_default": 0.08,  # the same with the default 32 taps (measured 2.2 %)
    "env_fis_merge_db": 50.0,  # merged FIS taps against the same pattern unmerged, probe map (measured 58–74 dB on fits)
    "env_fis_merged_share": 0.85,  # at most this share of a heavy-tailed lobe's 128 taps is left after merging
    "env_fis_gain_db": 3.0,    # FIS over the lobe table on a heavy-tailed 0.3° lobe under sky (measured 13 dB)
    "env_anisotropy_corr": 0.9,  # correlation of the anisotropy signal (image - image with tangents turned 90°)
                                 # real-time vs exact quadrature (satin, studio: measured 0.94 / 0.97 with 4 taps)
}


def shared_root() -> Path:
    env = os.environ.get("BRDFACTOR_SHARED_DATA")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent.parent / "shared" / "data"
        if (parent / "pyproject.toml").exists() and cand.is_dir():
            return cand
    return Path.cwd().parent / "shared" / "data"


def required() -> bool:
    """True when skips are failures (``BRDFACTOR_REQUIRE_SHARED=1``, CI)."""
    return os.environ.get(REQUIRE_ENV) == "1"


def expected_skip(reason: str) -> bool:
    """True when a skip with this *reason* is allowed in CI (:data:`EXPECTED_SKIPS`)."""
    return any(re.search(p, reason or "") for p in EXPECTED_SKIPS)


def unavailable(msg: str):
    """Skip the calling test because *msg* (something it needs is absent); in CI
    (:func:`required`) fail it instead. Never returns."""
    import pytest

    if required():
        pytest.fail(f"{msg} ({REQUIRE_ENV}=1)")
    pytest.skip(msg)


def shared_path(*parts: str) -> Path:
    """Path of a file under the shared data folder; skip (or fail in CI) if absent."""
    p = shared_root().joinpath(*parts)
    if not p.exists():
        unavailable(f"shared data {p} is absent")
    return p


@contextlib.contextmanager
def xvfb_display(screen: str = "640x480x24"):
    """A virtual X display for window tests: yields its ``DISPLAY`` name (``":N"``); skips
    (or, in CI, fails) when Xvfb is not installed; stops the server afterwards."""
    exe = shutil.which("Xvfb")
    if exe is None:
        unavailable("Xvfb is not installed")
    r, w = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(w), "-screen", "0", screen, "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    try:
        with os.fdopen(r) as fh:
            display = fh.readline().strip()
        if not display:
            unavailable("Xvfb did not report a display")
        yield f":{display}"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
