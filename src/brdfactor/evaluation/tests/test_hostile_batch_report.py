"""Hostile input to ``brdfactor batch`` and ``brdfactor report``, by class of input.

Every case must end in exit status 2 with one line on stderr (``brdfactor CMD: error: ...``),
no traceback, and create nothing: no output folder, no file anywhere under the test's
folder, nothing changed in an existing one. Validation happens before the first task or
fit, so every case is fast (in-process, through :func:`brdfactor.cli.main.main`).
"""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from brdfactor.cli.main import main
from brdfactor.testing import shared_path

LONG = "a" * 5000

#: class of input -> argument lists (after the command's sources); {out}, {tmp}, {curet}
#: are filled in by the test
COMMON = {
    "bad size": [["--size", "12by12"], ["--size", "0x0"], ["--size", "8"], ["--size", "100000x16"],
                 ["--size=-16x16"], ["--size", ""]],
    "bad count": [["--validation", "0"], ["--validation", "-1"], ["--validation", "abc"],
                  ["--validation", str(10 ** 12)], ["--samples", "0"], ["--samples", "-3"],
                  ["--samples", "1e12"], ["--samples", str(10 ** 12)], ["--seed", "-1"], ["--seed", "x"]],
    "bad methods": [["--methods", "bogus"], ["--methods", ","], ["--methods", "paper,bogus"],
                    ["--methods", ""]],
    "bad output": [["-o", "{tmp}/afile"], ["-o", "{tmp}/afile/sub"], ["-o", "{tmp}/foreign"], ["-o", ""],
                   ["-o", "/proc/brdfactor-no-such/x"]],
    "no output": [["--no-output-given"]],
}
BATCH = {
    **COMMON,
    "bad size": COMMON["bad size"] + [["--image-size", "3"]],
    "bad count": COMMON["bad count"] + [["--folds", "1"], ["--folds", "0"], ["--folds", "1000"],
                                        ["--workers", "-1"], ["--workers", str(10 ** 6)], ["--workers", "two"]],
    "bad scheduler": [["--scheduler", "garbage"], ["--scheduler", "tcp://host:99999"],
                      ["--scheduler", "tcp://"], ["--scheduler", "http://a b:1"]],
    "bad images": [["--images", "bogus"], ["--images", "sphere,teapot"]],
}
BAD_SOURCES = {
    "truncated file": ["{tmp}/trunc.binary"],
    "unrecognised file": ["{tmp}/junk.bin"],
    "unknown spec": ["no-such-model:x=1"],
    "bad model parameter": ["ggx:alpha=abc"],
    "unknown member": ["{curet}#bogus"],
    "member of a one-material file": ["{tmp}/trunc.binary#2"],
    "name too long": [LONG],
    "empty source": [""],
    "no source": [],
    "duplicate": ["lambert", "lambert"],
    "duplicate member spellings": ["{curet}#5", "{curet}#leather"],
}
#: batch only: a whole database and one of its members, a folder with nothing usable
BATCH_SOURCES = {**BAD_SOURCES, "database and its member": ["{curet}", "{curet}#5"],
                 "folder without material": ["{tmp}/emptydir"]}
#: the options of a case when it tests the sources (quick, in case validation let it through)
QUICK = {"batch": ["--workers", "0", "--images", "none", "--validation", "1000", "--samples", "2000",
                   "--methods", "svd1", "--no-progress"],
         "report": ["--no-gpu", "--no-sweeps", "--validation", "1000", "--samples", "2000", "--size", "16",
                    "--methods", "svd1", "--no-progress"]}


def _cases(command, options, sources):
    cases = []
    for cls, argss in options.items():
        cases += [pytest.param(command, ["lambert"], a, id=f"{command}-{cls}-{i}") for i, a in enumerate(argss)]
    cases += [pytest.param(command, s, [], id=f"{command}-{cls}") for cls, s in sources.items()]
    return cases


CASES = _cases("batch", BATCH, BATCH_SOURCES) + _cases("report", COMMON, BAD_SOURCES)


@pytest.fixture
def hostile(tmp_path):
    """A folder of hostile inputs: a truncated MERL file, junk, a plain file, a folder that
    is no batch or report, an empty folder."""
    (tmp_path / "trunc.binary").write_bytes(np.array([90, 90, 180], dtype=np.int32).tobytes() + b"\0" * 100)
    (tmp_path / "junk.bin").write_bytes(b"\x01\x02garbage")
    (tmp_path / "afile").write_text("not a folder")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "thesis.txt").write_text("mine")
    (tmp_path / "emptydir").mkdir()
    return tmp_path


def _snapshot(root):
    return {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in root.rglob("*")}


def _fill(args, tmp, needs_curet):
    curet = str(shared_path("curet", "abrdf.dat")) if needs_curet else ""
    return [a.format(tmp=tmp, out=tmp / "out", curet=curet) for a in args]


@pytest.mark.parametrize("command, sources, options", CASES)
def test_hostile_input_is_one_clean_line_and_creates_nothing(command, sources, options, hostile, capsys):
    needs_curet = any("{curet}" in a for a in sources)
    srcs, opts = _fill(sources, hostile, needs_curet), _fill(options, hostile, False)
    out = [] if any(a in ("-o", "--no-output-given") for a in opts) else ["-o", str(hostile / "out")]
    opts = [a for a in opts if a != "--no-output-given"]
    quick = [a for a in QUICK[command] if not options]  # the sources are under test: be quick
    before = _snapshot(hostile)
    rc = main([command, *srcs, *out, *quick, *opts])  # an unexpected exception fails the test: a traceback
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"brdfactor {command}: error: "), err
    assert "Traceback" not in err and len(lines[0]) < 2000
    assert not (hostile / "out").exists()
    assert _snapshot(hostile) == before  # nothing created, nothing changed


def test_through_the_real_command_line(hostile):
    """The installed entry point: one line, status 2, no traceback, no folder."""
    out = hostile / "out"
    for args in (["batch", "lambert", "-o", str(out), "--scheduler", "garbage"],
                 ["report", "lambert", "-o", str(out), "--size", "12by12"]):
        r = subprocess.run([sys.executable, "-m", "brdfactor.cli.main", *args], capture_output=True, text=True,
                           env={**os.environ, "XDG_RUNTIME_DIR": os.environ.get("XDG_RUNTIME_DIR", "/tmp")})
        assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
        assert not out.exists()


@pytest.mark.slow
def test_unreachable_scheduler_is_refused_before_anything_is_written(hostile, capsys):
    pytest.importorskip("distributed")
    rc = main(["batch", "lambert", "-o", str(hostile / "out"), "--scheduler", "tcp://127.0.0.1:1",
               "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot connect" in err and len(err.strip().splitlines()) == 1
    assert not (hostile / "out").exists()
