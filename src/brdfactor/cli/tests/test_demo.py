"""``brdfactor demo`` end to end: README command 1, on a small image and budget."""
from __future__ import annotations

import json

import pytest

from brdfactor.cli.main import main


@pytest.mark.parametrize("model", ["auto", "pqp"])
def test_the_demo_fits_renders_compares_and_writes_everything(tmp_path, capsys, model):
    """``demo`` (default ``--model auto``: ``fit --auto``) writes the factor file, the maps, the
    renders and the summary; the factored render is close to the exact one on the same pixels."""
    out = tmp_path / "demo"
    extra = ["--budget", "1300"] if model == "auto" else ["--model", "pqp", "--resolution", "12"]
    rc = main(["demo", "-o", str(out), "--material", "ggx:alpha=0.3", "--size", "96x80", "--samples", "8000",
               "--no-progress", *extra])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"] == model
    if model == "auto":
        assert summary["auto"]["selected"] and summary["storage_bytes_8bit"] <= 1300
        assert "least held-out log RMSE" in capsys.readouterr().out  # the candidate table is shown
    else:
        assert summary["layout"] == "pqp" and summary["resolutions"] == [[12, 12], [12, 12]]
    names = {p.name for p in out.iterdir()}
    assert {"ggx.bfac", "factors.png", "render.png", "exact.png", "difference.png", "comparison.png",
            "render_env.png", "summary.json"} <= names
    assert summary["image_metrics"]["psnr_masked"] > 30.0


@pytest.mark.parametrize("argv, word", [
    (["--model", "auto", "--resolution", "64"], "--model auto chooses"),
    (["--lam", "0.01"], "drop --lam"),
    (["--model", "pqp", "--budget", "3000"], "--budget is the storage limit of --model auto"),
    (["--budget", "ten"], "--budget must be a number of bytes"),
    (["--budget", "10"], "below the smallest representable model"),
])
def test_demo_options_that_do_not_go_together_are_one_clear_line(tmp_path, capsys, argv, word):
    out = tmp_path / "demo"
    rc = main(["demo", "-o", str(out), "--size", "64x64", "--no-progress", *argv])
    err = capsys.readouterr().err
    assert rc != 0 and word in err and "Traceback" not in err
    assert not out.exists()  # refused before any work
