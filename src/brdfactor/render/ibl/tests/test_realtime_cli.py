"""The command line of environment lighting: ``render --env`` (linear HDR output, Monte Carlo
comparison, errors), ``view``'s environment keys and ``bench render``'s env modes."""
from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from brdfactor.cli.main import main
from brdfactor.cli.view import ViewState
from brdfactor.errors import InputError
from brdfactor.factor.io import save
from brdfactor.factor.model import FactoredBRDF
from brdfactor.render.envmaps import get_envmap, read_linear_image


@pytest.fixture
def lambert_bfac(tmp_path):
    fac = FactoredBRDF([np.ones((8, 8, 3))] * 2, alpha=np.array([0.8, 0.6, 0.4]) / np.pi)
    return save(fac, tmp_path / "lam.bfac")


@pytest.mark.parametrize("suffix", [".exr", ".pfm"])
def test_render_env_writes_linear_radiance(tmp_path, lambert_bfac, suffix):
    pytest.importorskip("OpenEXR") if suffix == ".exr" else None
    out = tmp_path / f"out{suffix}"
    assert main(["render", str(lambert_bfac), "--cpu", "--size", "24x24", "--env", "white", "-o", str(out)]) == 0
    img = read_linear_image(out)
    assert img.shape == (24, 24, 3) and img[0, 0].sum() == 0
    lit = img.max(axis=2) > 0
    # radiance before exposure: a white furnace returns the albedo (float16 tables)
    np.testing.assert_allclose(np.median(img[lit], axis=0), [0.8, 0.6, 0.4], rtol=2e-3)


def test_render_env_compare_exact_by_monte_carlo(tmp_path, lambert_bfac, capsys):
    out = tmp_path / "c.png"
    rc = main(["render", str(lambert_bfac), "--cpu", "--size", "16x16", "--env", "sky", "--env-rotate", "45",
               "--env-intensity", "0.5", "-o", str(out), "--compare-exact", "lambert:albedo=0.8/0.6/0.4",
               "--mc-noise", "0.2", "--mc-max-spp", "64"])
    assert rc == 0
    m = json.loads((tmp_path / "c_metrics.json").read_text())
    assert m["env"] == "sky" and m["env_rotate"] == 45 and 2 <= m["exact_spp"] <= 64
    assert m["psnr"] > 20
    assert "vs exact" in capsys.readouterr().out


@pytest.mark.parametrize("argv, words", [
    (["--env-rotate", "10"], "need --env"),
    (["--env", "nowhere.hdr"], "nowhere.hdr"),
    (["--env", "sky", "--mc-noise", "2"], "--mc-noise"),
    (["--env", "sky", "--env-intensity", "-1"], "intensity"),
    (["-o", "{tmp}/x.jpg"], ".png or .exr"),
    (["--env", "sky", "--env-method", "sampled"], "--env-method"),
    (["--env", "sky", "--env-rows", "100"], "--env-rows"),
    (["--env-rows", "512"], "need --env"),
])
def test_render_env_errors(tmp_path, lambert_bfac, capsys, argv, words):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    base = ["render", str(lambert_bfac), "--cpu", "--size", "8x8"]
    if "-o" not in argv:
        base += ["-o", str(tmp_path / "x.png")]
    assert main(base + argv) == 2
    assert words in capsys.readouterr().err


def test_render_env_method_fis_on_the_cpu_twin(tmp_path, lambert_bfac, capsys):
    """``--env-method fis``: the FIS taps of the model's h factor; under a white environment a
    Lambertian's 32 fixed taps estimate its albedo within 15 % (12 % at grazing pixels: a
    broad lobe is the lobe table's, which gives it exactly)."""
    out = {}
    for method in ("fis", "lobe"):
        path = tmp_path / f"{method}.pfm"
        argv = ["render", str(lambert_bfac), "--cpu", "--size", "24x24", "--env", "white", "--env-method", method]
        assert main(argv + ["-o", str(path)]) == 0
        out[method] = read_linear_image(path)
    lit = out["lobe"].sum(axis=2) > 0
    np.testing.assert_allclose(out["lobe"][lit], np.broadcast_to([0.8, 0.6, 0.4], out["lobe"][lit].shape), rtol=2e-3)
    np.testing.assert_allclose(out["fis"][lit], out["lobe"][lit], rtol=0.15)


def test_view_switches_and_turns_environments():
    s = ViewState(2, n_envs=2)
    assert s.env_index == 0
    for want in (1, 2, 0):
        assert s.handle({"event_type": "key_down", "key": "e"}) and s.env_index == want
    assert s.handle({"event_type": "key_down", "key": "]"}) and s.env_rotation == 15.0
    s.handle({"event_type": "key_down", "key": "["})
    s.handle({"event_type": "key_down", "key": "["})
    assert s.env_rotation == 345.0
    assert not ViewState(1).handle({"event_type": "key_down", "key": "e"})  # no --env: nothing to switch


def test_view_switches_the_environment_method():
    """'m' steps through auto, lobe and fis (only under an environment); an unknown method
    names the valid ones."""
    s = ViewState(1, n_envs=1, env_method="lobe")
    for want in ("fis", "auto", "lobe"):
        assert s.handle({"event_type": "key_down", "key": "m"}) and s.env_method == want
    assert not ViewState(1).handle({"event_type": "key_down", "key": "m"})
    with pytest.raises(InputError, match="auto, lobe, fis"):
        ViewState(1, n_envs=1, env_method="split-sum")


@pytest.mark.gpu
def test_view_lights_a_factored_material_by_the_method_it_shows():
    """The window-free viewer: each method renders with its own renderer (one device), and the
    title says which table lit the material: for a heavy-tailed sharp lobe auto chose FIS."""
    from brdfactor.cli.view import _Viewer
    from brdfactor.render.meshes import get_mesh
    from brdfactor.render.renderer import Renderer

    from ...tests.scenes import gpu_or_skip
    from .support import heavy_tailed_model

    gpu_or_skip()
    mat = heavy_tailed_model()
    args = argparse.Namespace(texture_format="log8", lights=None)
    state = ViewState(1, n_envs=1, env_method="auto")
    mesh = get_mesh("sphere:res=16")
    view = _Viewer(args, None, None, "rgba8unorm", False, None, Renderer(env_method="auto"), None, mesh,
                   [("sharp", mat)], state, {}, envs=[get_envmap("sky")])
    view.device = view.renderer.device
    images, labels = {}, {}
    for method in ("auto", "lobe", "fis"):
        state.env_method = method
        lights, env, labels[method] = view.scene(mat)
        r = view.renderer_for(method)
        assert r.env_method == method and r.device is view.device and (method == "auto") == (r is view.renderer)
        images[method] = r.render(mesh, mat, state.camera(32, 32), lights, env=env).hdr
    assert labels["auto"].startswith("env sky 0°") and "auto: fis" in labels["auto"]
    assert labels["lobe"].endswith("lobe table") and "fis" in labels["fis"] and "taps" in labels["fis"]
    assert np.abs(images["lobe"] - images["fis"]).max() > 0.01 * images["fis"].max()


@pytest.mark.gpu
@pytest.mark.slow
def test_render_and_bench_under_an_environment(tmp_path, lambert_bfac):
    from brdfactor.bench import render

    from ...tests.scenes import gpu_or_skip

    gpu_or_skip()
    out = tmp_path / "g.png"
    assert main(["render", str(lambert_bfac), "--size", "48x40", "--env", "sky", "-o", str(out)]) == 0
    assert out.is_file()
    p = argparse.ArgumentParser()
    render.add_arguments(p)
    res = render.run(p.parse_args(["--frames", "1", "--size", "48x32", "--mesh", "sphere", "--lights", "1",
                                   "--no-tabulated", "--env", "white"]))
    for key in ("fps_env_factored", "fps_env_ggx", "fps_env_lambert", "ratio_env_factored_ggx"):
        assert res[key] > 0
    assert set(res["env_storage_bytes"]) == {"env_factored", "env_ggx", "env_lambert"}
    assert res["env_storage_bytes"]["env_factored"]["view_table"] > 0
