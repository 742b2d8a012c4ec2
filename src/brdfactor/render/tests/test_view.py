"""``brdfactor view``: the event-driven state, and a real window under Xvfb that draws
a non-empty frame (read back from the presented canvas texture)."""
import os
import subprocess
import sys

import numpy as np
import pytest

from brdfactor.cli.view import EXPOSURE_STEP, ViewState
from brdfactor.testing import xvfb_display

from .scenes import smooth_texture


def test_orbit_light_drag_materials_and_exposure():
    s = ViewState(3, exposure=1.0)
    eye0, light0 = s.eye(), s.light_direction()
    assert np.isclose(np.linalg.norm(eye0 - s.center), s.distance)
    s.handle({"event_type": "pointer_down", "x": 10, "y": 10, "button": 1, "modifiers": ()})
    assert s.handle({"event_type": "pointer_move", "x": 60, "y": 30})
    s.handle({"event_type": "pointer_up", "x": 60, "y": 30})
    assert not np.allclose(s.eye(), eye0) and np.allclose(s.light_direction(), light0)
    assert np.isclose(np.linalg.norm(s.eye() - s.center), s.distance)  # orbit keeps the distance
    eye1 = s.eye()
    for down in ({"button": 2, "modifiers": ()}, {"button": 1, "modifiers": ("Shift",)}):
        light_before = s.light_direction()
        s.handle({"event_type": "pointer_down", "x": 0, "y": 0, **down})
        s.handle({"event_type": "pointer_move", "x": 40, "y": -20})
        s.handle({"event_type": "pointer_up", "x": 40, "y": -20})
        assert np.allclose(s.eye(), eye1) and not np.allclose(s.light_direction(), light_before)
        assert np.isclose(np.linalg.norm(s.light_direction()), 1.0)
    assert not s.handle({"event_type": "pointer_move", "x": 99, "y": 99})  # no button held: nothing
    s.handle({"event_type": "key_down", "key": "3"})
    assert s.index == 2
    assert not s.handle({"event_type": "key_down", "key": "9"}) and s.index == 2  # no 9th material
    s.handle({"event_type": "key_down", "key": "n"})
    assert s.index == 0
    s.handle({"event_type": "key_down", "key": "p"})
    assert s.index == 2
    s.handle({"event_type": "key_down", "key": "+"})
    s.handle({"event_type": "key_down", "key": "+"})
    assert np.isclose(s.exposure, EXPOSURE_STEP ** 2)
    s.handle({"event_type": "key_down", "key": "-"})
    assert np.isclose(s.exposure, EXPOSURE_STEP)
    s.handle({"event_type": "key_down", "key": "t"})
    assert s.operator == "clamp"
    d = s.distance
    s.handle({"event_type": "wheel", "dy": 200.0})
    assert s.distance > d
    s.handle({"event_type": "key_down", "key": "r"})
    assert np.allclose(s.eye(), eye0) and s.exposure == 1.0
    s.handle({"event_type": "key_down", "key": "Escape"})
    assert s.quit
    cam = s.camera(64, 48)
    assert (cam.width, cam.height) == (64, 48)
    assert len(s.lights(8)) == 8


@pytest.fixture
def xvfb():
    with xvfb_display() as display:
        yield display


@pytest.mark.gpu
def test_view_opens_a_window_and_draws(tmp_path, xvfb):
    from PIL import Image

    from brdfactor.factor import FactoredBRDF, io

    from .scenes import gpu_or_skip

    gpu_or_skip()
    a = io.save(FactoredBRDF([smooth_texture(16, 1), smooth_texture(16, 2)], [2.0, 1.5, 1.0], "pqp"),
                tmp_path / "a.bfac")
    b = io.save(FactoredBRDF([smooth_texture(8, 3), smooth_texture(8, 4)], 1.0, "hd", "concentric"),
                tmp_path / "b.bfac")
    shot = tmp_path / "shot.png"
    env = dict(os.environ, DISPLAY=xvfb)
    r = subprocess.run([sys.executable, "-m", "brdfactor.cli.main", "view", str(a), str(b), "--frames", "3",
                        "--screenshot", str(shot), "--size", "160x120", "--lights", "8"],
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    img = np.asarray(Image.open(shot))
    assert img.shape == (120, 160, 3)
    lit = img.max(axis=2) > 10
    assert 0.05 < lit.mean() < 0.9  # an object on a black background
    assert img[lit].std() > 3  # shaded, not flat
    assert "ms per frame" in r.stdout


def test_view_argument_errors(capsys):
    from brdfactor.cli.main import main

    assert main(["view", "lambert:albedo=0.5", "--screenshot", "x.png"]) == 2
    assert "--frames" in capsys.readouterr().err
    assert main(["view", "lambert:albedo=0.5", "--size", "big"]) == 2


def test_view_without_a_display_is_a_clear_error(tmp_path):
    pytest.importorskip("glfw")
    from brdfactor.factor import FactoredBRDF, io

    a = io.save(FactoredBRDF([smooth_texture(8, 1), smooth_texture(8, 2)], 1.0, "pqp"), tmp_path / "a.bfac")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-m", "brdfactor.cli.main", "view", str(a), "--frames", "1"],
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "cannot open a window" in r.stderr and "Xvfb" in r.stderr
    assert "Traceback" not in r.stderr


def test_other_sources_are_tabulated_for_the_viewer(tmp_path):
    from brdfactor.cli.view import load_materials
    from brdfactor.factor import FactoredBRDF, io
    from brdfactor.render.materials import TabulatedMaterial

    a = io.save(FactoredBRDF([smooth_texture(8, 1), smooth_texture(8, 2)], 1.0, "pqp"), tmp_path / "a.bfac")
    notes = []
    mats = load_materials([str(a), "lambert:albedo=0.5"], progress=notes.append)
    assert isinstance(mats[0][1], FactoredBRDF)
    tab = mats[1][1]
    assert isinstance(tab, TabulatedMaterial) and tab.table.shape == (90, 90, 180, 3)
    assert "tabulating" in notes[0]
    # at θd = 0 (wi = wo) the Lambertian table holds ρ/π everywhere
    np.testing.assert_allclose(tab.table[:, 0, :, :], 0.5 / np.pi, rtol=1e-12)
