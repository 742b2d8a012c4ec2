"""The README's tour of the CLI runs as written: every line of its code block, in order,
in a fresh folder beside the shared data (``view`` in a virtual X display, where it opens
its window and runs until stopped); and so do the code blocks of its Python API section."""
from __future__ import annotations

import contextlib
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from brdfactor.testing import shared_root, unavailable, xvfb_display

README = Path(__file__).resolve().parents[3] / "README.md"
#: seconds a tour line may take (the report fits and sweeps two materials)
LINE_TIMEOUT_S = 600


def tour_lines() -> list:
    """The ``brdfactor ...`` lines of the tour's code block, comments dropped."""
    text = README.read_text("utf-8")
    block = text.split("## A tour of the CLI", 1)[1].split("```sh", 1)[1].split("```", 1)[0]
    lines = []
    for line in block.splitlines():
        line = re.split(r"\s{2,}#\s", line.strip(), maxsplit=1)[0].strip()  # "cmd   # comment"
        if line.startswith("brdfactor "):
            lines.append(line)
    return lines


def api_blocks() -> list:
    """The ``python`` code blocks of the README's "The Python API" section, in order."""
    text = README.read_text("utf-8").split("## The Python API", 1)[1].split("\n## ", 1)[0]
    return [part.split("```", 1)[0] for part in text.split("```python\n")[1:]]


def test_the_tour_has_every_command():
    names = {line.split()[1] for line in tour_lines()}
    assert {"sources", "info", "directions", "eval", "fit", "render", "export", "view", "report", "batch",
            "bench"} <= names


@pytest.mark.slow
def test_the_readme_tour_runs_as_written(tmp_path):
    data = shared_root()
    if not data.is_dir():
        unavailable(f"shared data {data} is absent")
    (tmp_path / "shared").mkdir()
    (tmp_path / "shared" / "data").symlink_to(data, target_is_directory=True)
    work = tmp_path / "work"
    work.mkdir()
    entry = [sys.executable, "-c", "import sys; from brdfactor.cli.main import main; sys.exit(main())"]
    env = dict(os.environ, XDG_RUNTIME_DIR=os.environ.get("XDG_RUNTIME_DIR", str(tmp_path)))
    with contextlib.ExitStack() as stack:
        for line in tour_lines():
            args = shlex.split(line)[1:]
            if args[0] == "view":
                name = stack.enter_context(xvfb_display("1280x1024x24"))
                proc = subprocess.Popen(entry + args, cwd=work, env=dict(env, DISPLAY=name),
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                try:  # a window that stays open until its user quits: running is success
                    out, err = proc.communicate(timeout=20)
                    assert proc.returncode == 0, f"{line}\n{err}"
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.communicate()
                continue
            r = subprocess.run(entry + args, cwd=work, env=env, capture_output=True, text=True,
                               timeout=LINE_TIMEOUT_S)
            assert r.returncode == 0, f"{line}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    for made in ("dirs.npz", "f.npz", "satin.bfac", "leather.bfac", "satin.png", "shader/wgsl", "shader/glsl",
                 "report/index.html", "batch", "bench-sources.json"):
        assert (work / made).exists(), made


@pytest.mark.slow
@pytest.mark.gpu
def test_the_readme_python_api_runs_as_written(tmp_path):
    """One script of the API blocks (the second uses the first's ``src`` and ``fac``), run in a
    fresh folder beside the shared data: fitting, fit --auto, saving, rendering under a light
    and an environment, the Monte Carlo reference and its figures."""
    data = shared_root()
    if not data.is_dir():
        unavailable(f"shared data {data} is absent")
    blocks = api_blocks()
    assert len(blocks) == 2 and "fit_auto" in blocks[0] and "monte_carlo_image" in blocks[1]
    (tmp_path / "shared").mkdir()
    (tmp_path / "shared" / "data").symlink_to(data, target_is_directory=True)
    work = tmp_path / "work"
    work.mkdir()
    script = "\n".join(blocks) + "\nprint('figures', image_figures(ref, rt.hdr, gb.mask, stderr=mc.stderr))\n"
    (work / "api.py").write_text(script, "utf-8")
    env = dict(os.environ, XDG_RUNTIME_DIR=os.environ.get("XDG_RUNTIME_DIR", str(tmp_path)))
    r = subprocess.run([sys.executable, "api.py"], cwd=work, env=env, capture_output=True, text=True,
                       timeout=LINE_TIMEOUT_S)
    assert r.returncode == 0, f"{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    assert (work / "satin.bfac").is_file() and "'psnr'" in r.stdout
