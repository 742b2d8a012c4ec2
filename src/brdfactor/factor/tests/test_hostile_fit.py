"""Hostile input to ``brdfactor fit``, by class of input: every case exits with status 2
and one line on stderr naming the problem, never a traceback, finishes quickly (work is
bounded before anything is allocated), and leaves no output file behind."""
from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from brdfactor.cli.main import main
from brdfactor.testing import shared_path

#: seconds a refused fit may take (the checks come before any sampling or solving)
BOUND_S = 20

#: (options, a word of the message): numbers out of range or not numbers at all
BAD_NUMBERS = {
    "resolution 0": (["--resolution", "0"], "--resolution"),
    "resolution huge": (["--resolution", "100000"], "1..1024"),
    "resolution not int": (["--resolution", "8,x"], "integers"),
    "resolution per texture too many": (["--resolution", "8,8,8"], "resolution"),
    "samples 0": (["--samples", "0"], "positive count"),
    "samples negative": (["--samples", "-5"], "positive count"),
    "samples absurd": (["--samples", str(10 ** 12)], "more than the limit"),
    "samples not int": (["--samples", "lots"], "integer"),
    "validation negative": (["--validation", "-1"], "validation"),
    "refine negative": (["--refine", "-3"], "refine"),
    "refine with log": (["--refine", "2", "--interpolation", "log"], "refine"),
    "seed negative": (["--seed", "-1"], "seed"),
    "seed not int": (["--seed", "x"], "integer"),
    "cv 1": (["--cv", "1"], "K >= 2"),
    "lam negative": (["--lam", "-1"], "--lam"),
    "lam nan": (["--lam", "nan"], "--lam"),
    "lam text": (["--lam", "big"], "--lam"),
    "max memory text": (["--max-memory", "lots"], "--max-memory"),
    "max memory tiny": (["--max-memory", "1K"], "more than the limit"),
    "steps 0": (["--kd", "--steps", "0"], "steps"),
    "steps text": (["--steps", "many"], "integer"),
    "budget text": (["--auto", "--budget", "6K"], "--budget must be a number"),
    "budget 0": (["--auto", "--budget", "0"], "--budget must be > 0"),
    "budget below the smallest model": (["--auto", "--budget", "50"], "smallest representable"),
    "budget without auto": (["--budget", "6204"], "add --auto"),
    "auto with a layout": (["--auto", "--layout", "hd"], "--auto chooses"),
    "auto with kd": (["--auto", "--kd"], "--auto chooses"),
    "refine with a sum": (["--layout", "pqp+pqp", "--interpolation", "linear", "--refine", "2"], "refine"),
    "polar on an anisotropic source": (["--map", "polar"], "anisotropic"),
}

#: (options, a word of the message): registry names that do not exist
BAD_NAMES = {
    "layout": (["--layout", "pqx"], "valid choices: hd, pp, pqp, pqpd, pqr"),
    "map": (["--map", "spherical"], "valid choices: concentric"),
    "map parameter": (["--map", "parabolic:bend=2"], "takes shrink"),
    "map shrink": (["--map", "parabolic:shrink=2"], "shrink"),
    "solver": (["--solver", "cg"], "valid choices: fast"),
    "weights": (["--weights", "area"], "valid choices: cosine"),
    "invalid": (["--invalid", "drop"], "valid choices: dark, floor, mask"),
    "interpolation": (["--interpolation", "cubic"], "valid choices: linear, log"),
    "layout in a sum": (["--layout", "pqp+pqx"], "valid choices: hd, pp, pqp"),
    "layout sum of four": (["--layout", "pp+pp+pp+pp"], "at most 3 terms"),
    "layout sum with an empty term": (["--layout", "pqp+"], "valid choices"),
}

#: sources that cannot be fitted
BAD_SOURCES = {
    "no such file": ("missing.binary", "missing.binary"),
    "unknown model": ("nosuchmodel", "unknown model"),
    "model parameter out of range": ("ggx:alpha=7", "alpha"),
    "no valid value": ("lambert:albedo=0", "no valid sample"),
    "spec too long": ("x" * 5000, "characters"),
}


def _run(args, capsys):
    """main() under a time bound; -> (status, stderr)."""
    def alarm(signum, frame):
        raise TimeoutError(f"brdfactor {' '.join(args)[:80]} ran over {BOUND_S} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(BOUND_S)
    try:
        rc = main(args)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return rc, capsys.readouterr().err


def _check_refused(rc, err, word, out):
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("brdfactor fit: error:"), err
    assert word in lines[0], (word, err)
    assert "Traceback" not in err
    assert not out.exists() and not any(p.name.startswith(".") for p in out.parent.iterdir()), "partial output"


@pytest.mark.parametrize("case", sorted(BAD_NUMBERS))
def test_bad_numbers(case, tmp_path, capsys):
    opts, word = BAD_NUMBERS[case]
    out = tmp_path / "f.bfac"
    source = "ggx-aniso" if "anisotropic" in case else "lambert"
    rc, err = _run(["fit", source, "-o", str(out), "--no-progress", "--samples", "500", *opts], capsys)
    _check_refused(rc, err, word, out)


@pytest.mark.parametrize("case", sorted(BAD_NAMES))
def test_bad_names(case, tmp_path, capsys):
    opts, word = BAD_NAMES[case]
    out = tmp_path / "f.bfac"
    rc, err = _run(["fit", "lambert", "-o", str(out), "--no-progress", "--samples", "500", *opts], capsys)
    _check_refused(rc, err, word, out)


@pytest.mark.parametrize("case", sorted(BAD_SOURCES))
def test_bad_sources(case, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec, word = BAD_SOURCES[case]
    out = tmp_path / "f.bfac"
    rc, err = _run(["fit", spec, "-o", str(out), "--no-progress", "--samples", "500", "--resolution", "4"], capsys)
    _check_refused(rc, err, word, out)


def test_bad_curet_member(tmp_path, capsys):
    out = tmp_path / "f.bfac"
    spec = f"{shared_path('curet', 'abrdf.dat')}#-1"
    rc, err = _run(["fit", spec, "-o", str(out), "--no-progress"], capsys)
    _check_refused(rc, err, "not a sample number", out)


@pytest.mark.parametrize("case", ["folder", "parent is a file", "device full"])
def test_bad_outputs_lose_nothing(case, tmp_path, capsys):
    """An output that cannot be written is refused cleanly; nothing else is touched."""
    if case == "folder":
        out = tmp_path / "d.bfac"
        out.mkdir()
    elif case == "parent is a file":
        (tmp_path / "file").write_text("keep")
        out = tmp_path / "file" / "f.bfac"
    else:
        if not os.path.exists("/dev/full"):
            pytest.skip("no /dev/full on this system")
        out = "/dev/full"
    rc, err = _run(["fit", "lambert", "-o", str(out), "--no-progress", "--samples", "500", "--resolution", "4",
                    "--validation", "0"], capsys)
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    if case == "parent is a file":
        assert (tmp_path / "file").read_text() == "keep"
    if case == "device full":
        assert not os.path.isfile("/dev/full")  # still the device, never replaced


def test_the_real_program_prints_no_traceback(tmp_path):
    """The installed entry point, end to end: a usage error and a bad value, one line each."""
    for args in (["fit", "lambert"], ["fit", "lambert", "-o", str(tmp_path / "x.bfac"), "--seed", "-1"]):
        r = subprocess.run([sys.executable, "-c", "import sys; from brdfactor.cli.main import main; "
                            "sys.exit(main())", *args], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
