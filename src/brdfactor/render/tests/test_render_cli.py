"""``brdfactor render``: end to end (CPU reference and GPU), option parsing, user errors."""
from __future__ import annotations

import json

import numpy as np
import pytest

from brdfactor.cli.main import main
from brdfactor.cli.render import parse_camera, parse_light
from brdfactor.errors import SpecError
from brdfactor.factor.io import save
from brdfactor.factor.model import FactoredBRDF
from brdfactor.testing import TOL


def read_png(p):
    from PIL import Image

    return np.asarray(Image.open(p))


@pytest.fixture
def lambert_bfac(tmp_path):
    ones = np.ones((8, 8, 3))
    fac = FactoredBRDF([ones, ones], alpha=np.array([0.8, 0.6, 0.4]) / np.pi, layout="pqp",
                       maps="parabolic")
    return save(fac, tmp_path / "lam.bfac")


def test_cpu_render_and_compare(tmp_path, lambert_bfac, capsys):
    out = tmp_path / "r" / "out.png"
    rc = main(["render", str(lambert_bfac), "--cpu", "--size", "40x32", "-o", str(out),
               "--compare-exact", "lambert:albedo=0.8/0.6/0.4", "--hdr"])
    assert rc == 0
    im = read_png(out)
    assert im.shape == (32, 40, 3) and im.max() > 100 and im[0, 0].sum() == 0   # lit sphere, black corner
    for suffix in ("_exact.png", "_diff.png", "_metrics.json", "_exact.pfm"):
        assert (tmp_path / "r" / f"out{suffix}").is_file()
    assert (tmp_path / "r" / "out.pfm").is_file()
    m = json.loads((tmp_path / "r" / "out_metrics.json").read_text())
    assert m["psnr"] == "Infinity" or m["psnr"] > 200     # the factored Lambertian is the Lambertian
    assert m["flip"] == 0.0 and m["covered_pixels"] > 300
    printed = capsys.readouterr().out
    assert "PSNR" in printed and "FLIP" in printed


def test_cpu_render_detects_a_difference(tmp_path):
    out = tmp_path / "out.png"
    rc = main(["render", "ggx:alpha=0.2", "--cpu", "--size", "48x48", "-o", str(out),
               "--compare-exact", "ggx:alpha=0.3", "--light", "dir:0,0.3,1:4", "--camera", "0,0,3"])
    assert rc == 0
    m = json.loads((tmp_path / "out_metrics.json").read_text())
    assert 10 < m["psnr"] < 60 and 0 < m["flip"] < 1


def test_parse_light_and_camera():
    li = parse_light("point:1,2,3:4")
    assert li.kind == "point" and li.position.tolist() == [1, 2, 3] and li.intensity.tolist() == [4, 4, 4]
    li = parse_light("dir:0,0,2:1,0.5,0.25")
    assert li.kind == "directional" and li.position.tolist() == [0, 0, 1]
    c = parse_camera("90,0,2", 10, 10)
    np.testing.assert_allclose(c.eye, [2, 0, 0], atol=1e-12)
    c = parse_camera("eye=0,1,4 target=0,0.5,0 fov=30", 10, 20)
    assert c.fov_y == 30 and c.eye.tolist() == [0, 1, 4] and c.height == 20
    for bad in ("sun:0,0,1", "dir:0,0", "dir:0,0,0", "point:1,2,3:-1", "dir:a,b,c", "dir:0,0,1:1,2"):
        with pytest.raises(SpecError):
            parse_light(bad)
    for bad in ("1,2", "eye=0,0,0", "zoom=3", "0,0,-1", "0,90,3", "0,0,3,200"):
        with pytest.raises(SpecError):
            parse_camera(bad, 10, 10)


@pytest.mark.parametrize("argv, words", [
    (["--light", "dir:1,2"], "--light"),
    (["--light", "lamp:1,2,3"], "--light"),
    (["--mesh", "cube"], "unknown mesh"),
    (["--size", "12by12"], "--size"),
    (["--camera", "1,2"], "--camera"),
    (["--exposure", "-1"], "--exposure"),
])
def test_cli_errors_one_line_no_output(tmp_path, capsys, argv, words):
    out = tmp_path / "out.png"
    rc = main(["render", "lambert", "--cpu", "--size", "16x16", "-o", str(out), *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and words in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_cli_error_bad_mesh_file_and_output(tmp_path, capsys):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\n")
    rc = main(["render", "lambert", "--mesh", str(bad), "-o", str(tmp_path / "o.png")])
    err = capsys.readouterr().err
    assert rc == 2 and str(bad) in err and err.count("\n") == 1
    rc = main(["render", "lambert", "--cpu", "-o", str(tmp_path / "o.jpg")])
    assert rc == 2 and ".png" in capsys.readouterr().err
    rc = main(["render", "no-such-model", "--cpu", "-o", str(tmp_path / "o.png")])
    assert rc == 2
    # a mesh other than the sphere cannot be shaded without the GPU G-buffer
    rc = main(["render", "lambert", "--cpu", "--mesh", "torus", "-o", str(tmp_path / "o.png")])
    assert rc == 2 and "G-buffer" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.obj"]


@pytest.mark.gpu
def test_gpu_render_factored_vs_exact(tmp_path, lambert_bfac):
    from brdfactor.render.tests.scenes import gpu_or_skip

    gpu_or_skip()
    out = tmp_path / "g.png"
    rc = main(["render", str(lambert_bfac), "--mesh", "teapot:res=4", "--size", "96x80", "-o", str(out),
               "--compare-exact", "lambert:albedo=0.8/0.6/0.4"])
    assert rc == 0
    m = json.loads((tmp_path / "g_metrics.json").read_text())
    assert m["render"] == "GPU" and m["covered_pixels"] > 500
    assert m["psnr_masked"] > TOL["gpu_lambert_psnr"]
    assert read_png(out).shape == (80, 96, 3)


@pytest.mark.gpu
def test_gpu_gbuffer_cpu_shading(tmp_path):
    from brdfactor.render.tests.scenes import gpu_or_skip

    gpu_or_skip()
    out = tmp_path / "k.png"
    rc = main(["render", "ggx:alpha=0.3", "--mesh", "knot:res=4", "--size", "64x64", "-o", str(out)])
    assert rc == 0
    im = read_png(out)
    assert im.shape == (64, 64, 3) and im.max() > 50 and im[0, 0].sum() == 0
