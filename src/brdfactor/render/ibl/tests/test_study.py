"""The IBL study's options on a tiny configuration: models, cache, exact sampler, targets,
summary (one material, the sphere, ``sky``, 16² images, a few spp)."""
from __future__ import annotations

import json

import numpy as np
import pytest

import brdfactor
from brdfactor.errors import InputError
from brdfactor.render.ibl import study

from ...tests.scenes import gpu_or_skip

pytestmark = pytest.mark.gpu

TINY = {"materials": ["satin"], "envs": ["sky"], "meshes": ["sphere"], "sizes": {"sphere": 16},
        "noise": 0.5, "max_spp": 8, "variants": False}


def _quick(spec):
    return brdfactor.fit(spec, resolution=8, samples=3000, validation=0, progress=False)


def _quick_kd(spec):
    return brdfactor.fit(spec, resolution=8, samples=3000, validation=0, kd=True, progress=False)


@pytest.fixture(scope="module")
def renderer():
    gpu_or_skip()
    from brdfactor.render.renderer import Renderer

    return Renderer(hdr_format="rgba32float")


@pytest.fixture
def quick_models(monkeypatch):
    """The study's models replaced by tiny fits (the real ones take seconds to a minute)."""
    calls = []

    def counted(fn):
        def inner(spec):
            calls.append(spec)
            return fn(spec)
        return inner

    monkeypatch.setitem(study.MODELS, "pqp32", counted(_quick))
    monkeypatch.setitem(study.MODELS, "auto", counted(_quick_kd))
    return calls


def test_study_models_cache_and_summary(tmp_path, quick_models, renderer):
    out, cache = tmp_path / "s.json", tmp_path / "cache"
    res = study.run(str(out), models=("pqp32", "auto"), cache=str(cache), exact_sampler="pqp32",
                    renderer=renderer, **TINY)
    assert sorted(res["cases"]) == ["satin/auto/sphere/sky", "satin/pqp32/sphere/sky"]
    assert len(quick_models) == 2
    assert sorted(p.name for p in cache.glob("*.bfac")) == ["satin-auto.bfac", "satin-pqp32.bfac"]
    assert len(list((cache / "mc").glob("*.npz"))) == 3          # one exact reference, shared by the models
    a, b = res["cases"]["satin/pqp32/sphere/sky"], res["cases"]["satin/auto/sphere/sky"]
    assert a["mc_exact"] == b["mc_exact"]
    assert 2 <= a["mc_factored"]["spp"] <= TINY["max_spp"]
    for case in (a, b):
        t = case["targets"]
        assert t["points_db"] == case["factored_vs_exact_points"]["psnr"]
        assert "psnr_noise_ceiling" in case["factored_vs_exact_env"] and "variants" not in case
        if t["env_gap_db"] is not None:
            assert t["env_within_1db"] == (abs(t["env_gap_db"]) <= study.TARGET_GAP_DB)
    assert json.loads(out.read_text())["options"]["models"] == ["pqp32", "auto"]
    # a rerun neither refits nor reintegrates: the same figures from the cache
    again = study.run(str(tmp_path / "t.json"), models=("pqp32", "auto"), cache=str(cache), exact_sampler="pqp32",
                      renderer=renderer, **TINY)
    assert len(quick_models) == 2
    for key, case in res["cases"].items():
        assert again["cases"][key]["mc_factored"] == case["mc_factored"]
        assert again["cases"][key]["factored_vs_exact_env"]["psnr"] == case["factored_vs_exact_env"]["psnr"]
    md = study.summary_markdown(res)
    assert "### Model `auto`" in md and md.count("| satin | sphere | sky |") == 2
    v = study.verdicts(res["cases"])
    assert sorted(v) == ["satin/auto", "satin/pqp32"] and sum(v["satin/auto"]["env"]) == 1
    assert sum(v["satin/auto"]["env_no_worse"]) == 1 and "env no worse than points" in md


def test_study_best_sampler_and_variants(tmp_path, quick_models, renderer):
    res = study.run(str(tmp_path / "s.json"), models=("pqp32",), exact_sampler="best", renderer=renderer,
                    **{**TINY, "variants": True})
    case = res["cases"]["satin/pqp32/sphere/sky"]
    pilot = case["mc_exact"]["pilot_noise"]
    assert sorted(pilot) == ["cosine", "pqp32"] and case["mc_exact"]["sampler"] == min(pilot, key=pilot.get)
    assert case["mc_factored"]["sampler"] == "own" and "median_cut_64" in case["variants"]


def test_study_main_passes_its_options(tmp_path, monkeypatch):
    seen = {}

    def fake_run(out, materials, envs, meshes, **kw):
        seen.update(out=out, materials=materials, envs=envs, meshes=meshes, **kw)
        return {"cases": {}, "options": {"models": kw["models"]}}

    monkeypatch.setattr(study, "run", fake_run)
    md = tmp_path / "s.md"
    assert study.main(["-o", "x.json", "--materials", "satin", "--meshes", "sphere,venus", "--envs", "sky",
                       "--model", "pqp32,auto", "--size", "sphere=16,venus=24", "--noise", "0.5",
                       "--max-spp", "8", "--max-spp-exact", "16", "--exact-sampler", "cosine", "--cache", "c",
                       "--no-variants", "--summary", str(md), "--env-rows", "256"]) == 0
    assert seen == {"out": "x.json", "materials": ["satin"], "envs": ["sky"], "meshes": ["sphere", "venus"],
                    "models": ["pqp32", "auto"], "sizes": {"sphere": 16, "venus": 24}, "cache": "c",
                    "exact_sampler": "cosine", "noise": 0.5, "max_spp": 8, "max_spp_exact": 16, "variants": False,
                    "env_rows": 256}
    assert md.read_text().startswith("Options:")


def test_noise_corrected_and_sizes():
    assert study.noise_corrected(40.0, 40.0) is None and study.noise_corrected(40.0, 42.9) is None
    assert study.noise_corrected(30.0, 60.0) == pytest.approx(30.0, abs=0.01)
    assert study.noise_corrected(40.0, 43.02) == pytest.approx(43.0, abs=0.05)
    assert study.parse_sizes("48", ["sphere", "venus"]) == {"sphere": 48, "venus": 48}
    assert study.parse_sizes("venus=128", ["sphere", "venus"]) == {"sphere": 96, "venus": 128}
    with pytest.raises(InputError):
        study.fitted_model("satin", "satin", "nope")
    with pytest.raises(InputError):
        study.run("x.json", exact_sampler="nope")
    assert study.exact_guides("cosine", {"pqp32": 1}, None) == {"cosine": None}
    assert study.exact_guides("auto", {"pqp32": 1}, lambda m: m) == {"auto": "auto"}
    assert study.exact_guides("best", {"pqp32": 1}, None) == {"cosine": None, "pqp32": 1}


def test_guide_sampler_is_unbiased_for_the_exact_brdf():
    """The exact reference with a factored guide agrees with cosine sampling (both unbiased)."""
    from brdfactor.render.ibl.montecarlo import integrate_gbuffer

    from .support import sphere

    cam, gb = sphere(12)
    fac, exact = _quick("satin"), brdfactor.open_source("satin")
    a = integrate_gbuffer(gb, cam, "sky", exact, spp=64, brdf_sampler=study.guide_sampler(fac))
    b = integrate_gbuffer(gb, cam, "sky", exact, spp=64)
    m = a.mask
    diff = a.radiance[m].mean() - b.radiance[m].mean()
    sigma = np.sqrt((a.stderr_gray[m] ** 2).sum() + (b.stderr_gray[m] ** 2).sum()) / m.sum()
    assert abs(diff) <= 4.5 * sigma


def test_targets_judge_noise_corrected_figures():
    def case(rt, rt_ceil, env, env_ceil, pts):
        c = {"realtime_vs_mc": {"psnr": rt, "psnr_noise_ceiling": rt_ceil,
                                "psnr_noise_corrected": study.noise_corrected(rt, rt_ceil)},
             "factored_vs_exact_env": {"psnr": env, "psnr_noise_ceiling": env_ceil,
                                       "psnr_noise_corrected": study.noise_corrected(env, env_ceil)},
             "factored_vs_exact_points": {"psnr": pts}}
        return study.targets(c)

    t = case(40.0, 60.0, 30.0, 60.0, 30.5)
    assert t["realtime_ge_35db"] and t["env_within_1db"] and t["env_gap_db"] == pytest.approx(-0.5, abs=0.01)
    t = case(34.0, 36.0, 20.0, 60.0, 30.0)       # RT noise-limited below 35; env 10 dB worse
    assert t["realtime_ge_35db"] is None and t["env_within_1db"] is False and t["env_no_worse_1db"] is False
    t = case(40.0, 60.0, 35.0, 60.0, 30.0)       # env 5 dB better than the point lights
    assert t["env_within_1db"] is False and t["env_no_worse_1db"] is True
    t = case(36.0, 37.0, 29.0, 30.0, 29.0)       # RT over 35 even with the noise; env noise-limited
    assert t["realtime_ge_35db"] is True and t["env_within_1db"] is None and t["env_gap_db"] is None
    assert t["env_no_worse_1db"] is True          # ... but its measured figure is no worse already
    t = case(36.0, 37.0, 25.0, 26.0, 29.0)       # env noise-limited and measured 4 dB worse: unknown
    assert t["env_no_worse_1db"] is None and t["env_gap_db"] is None
    assert case(30.0, 60.0, 30.0, 60.0, 30.0)["realtime_ge_35db"] is False
