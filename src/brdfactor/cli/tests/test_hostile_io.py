"""Hostile input to the I/O commands (``eval``, ``directions``, ``info``, ``export``,
``sources``), by class of input: every case exits with status 2 and one line on stderr
that names the file or the problem, never a traceback, and leaves no output behind.

Most cases run ``main()`` in-process (a traceback there is an uncaught exception, so the
test fails); a sample runs the real ``brdfactor`` program in a subprocess.
"""
from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from brdfactor.cli.main import main
from brdfactor.testing import shared_path

LONG = "a" * 5000
NBRDF = ("merl-nbrdf", "brass.h5")
CURET = ("curet", "abrdf.dat")


# -- fixtures ---------------------------------------------------------------------------
@pytest.fixture
def work(tmp_path, monkeypatch):
    """An empty working folder holding the hostile inputs under ``in/``."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "in").mkdir()
    return tmp_path


def _h5_without_weights(path: Path) -> None:
    import h5py

    with h5py.File(path, "w") as fh:
        fh["dense_1/dense_1/kernel:0"] = np.zeros((6, 21))      # the rest is missing


def _bfac(path: Path) -> None:
    main(["fit", "ggx:alpha=0.3", "-o", str(path), "--resolution", "8", "--samples", "2000",
          "--validation", "500", "--no-progress"])


#: damaged files, each claimed by its extension or magic for one format:
#: name -> (writer, a word its reader's message must hold)
CORRUPTED = {
    "truncated.h5": (lambda p: p.write_bytes(shared_path(*NBRDF).read_bytes()[:1000]), "HDF5"),
    "magic-only.h5": (lambda p: p.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(64)), "HDF5"),
    "hdf5-no-extension.bin": (lambda p: p.write_bytes(shared_path(*NBRDF).read_bytes()[:1000]), "HDF5"),
    "missing-weights.h5": (_h5_without_weights, "missing"),
    "broken.npz": (lambda p: p.write_bytes(b"PK\x03\x04" + bytes(40)), "npz"),
    "no-f.npz": (lambda p: np.savez(p, wi=np.zeros((2, 3)), wo=np.zeros((2, 3))), "missing"),
    "zip-no-extension.bin": (lambda p: np.savez(open(p, "wb"), x=np.zeros(3)), "unknown arrays"),
    "garbage.binary": (lambda p: p.write_bytes(b"garbage"), "truncated"),
    "garbage.bsdf": (lambda p: p.write_bytes(b"garbage"), "tensor_file"),
    "garbage.bfac": (lambda p: p.write_bytes(b"garbage"), "factor file"),
    "garbage.csv": (lambda p: p.write_bytes(b"garbage\n1,2\n"), "column"),
    "garbage.dat": (lambda p: p.write_bytes(b"garbage"), "table.txt"),
}

#: specs that must be refused: spec -> a word of the message (the paths are filled in)
BAD_SPECS = {
    "too long": (LONG, "5000 characters"),
    "too long path": ("/tmp/" + LONG + ".h5", "too long"),
    "too long model params": ("ggx:" + ",".join(f"p{i}=1" for i in range(1500)), "1500 unknown parameters"),
    "control characters": ("ab\x01c", "no such file"),
    "NUL byte": ("a\0b.h5", "NUL"),
    "missing file with options": ("missing.h5?phi_d=raw", "missing.h5"),
    "member -1": ("{curet}#-1", "not a sample number"),
    "member +5": ("{curet}#+5", "not a sample number"),
    "member 1.5": ("{curet}#1.5", "not a sample number"),
    "member 0": ("{curet}#0", "1-61"),
    "member 62": ("{curet}#62", "not in this file"),
    "member huge": ("{curet}#99999999999999999999", "unknown CURET sample"),
    "member unknown name": ("{curet}#velour", "7 (velvet)"),
    "member empty": ("{curet}#", "empty member"),
    "two members": ("{curet}#5#6", "two '#MEMBER'"),
    "member of a one-material file": ("{nbrdf}#3", "one material"),
    "duplicate model parameter": ("ggx:alpha=0.1,alpha=0.2", "'alpha' is given twice"),
    "duplicate reader option": ("{nbrdf}?phi_d=raw,phi_d=fold", "'phi_d' is given twice"),
    "unknown reader option": ("{nbrdf}?lookup=nearest", "valid: phi_d={symmetric|fold|raw}"),
    "bad reader option value": ("{nbrdf}?phi_d=bogus", "valid values: symmetric, fold, raw"),
    "reader option without value": ("{nbrdf}?phi_d", "not name=value"),
    "empty reader options": ("{nbrdf}?", "nothing after '?'"),
    "two option parts": ("{nbrdf}?phi_d=raw?phi_d=raw", "two '?OPTIONS'"),
    "option of a format without options": ("{curet}?k=3#5", "has none"),
    "model parameter without name": ("ggx:=3", "no name"),
    "model parameter not a number": ("ggx:alpha=abc", "not a number"),
}


def _fill(spec: str) -> str:
    if "{curet}" in spec:
        spec = spec.replace("{curet}", str(shared_path(*CURET)))
    if "{nbrdf}" in spec:
        spec = spec.replace("{nbrdf}", str(shared_path(*NBRDF)))
    return spec


def _listing(root: Path) -> set:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def refused(argv, capsys, root: Path, *, words=()) -> str:
    """Run ``brdfactor argv``: status 2, one stderr line holding *words*, nothing new on disk."""
    before = _listing(root)
    capsys.readouterr()
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, (argv, err)
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"brdfactor {argv[0]}: error: "), err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert len(lines[0]) < 2000, f"message of {len(lines[0])} characters"
    assert _listing(root) == before, f"left behind: {_listing(root) - before}"
    return lines[0]


# -- specs ------------------------------------------------------------------------------
@pytest.mark.parametrize("case", sorted(BAD_SPECS))
@pytest.mark.parametrize("command", ["info", "eval"])
def test_bad_spec(case, command, work, capsys):
    spec, word = BAD_SPECS[case]
    spec = _fill(spec)
    argv = ["info", spec] if command == "info" else ["eval", spec, "--pairs", "10", "-o", "f.npz"]
    refused(argv, capsys, work, words=(word,))


@pytest.mark.parametrize("name", sorted(CORRUPTED))
def test_corrupted_file_gets_its_readers_message(name, work, capsys):
    write, word = CORRUPTED[name]
    path = work / "in" / name
    write(path)
    for argv in (["info", str(path)], ["eval", str(path), "--pairs", "5", "-o", "f.npz"],
                 ["export", str(path), "--wgsl", "sh"]):
        line = refused(argv, capsys, work, words=(name, word))
        assert "unrecognised file format" not in line


@pytest.mark.parametrize("kind", ["fifo", "char device", "folder of nothing"])
def test_non_regular_input_is_refused_without_hanging(kind, work, capsys):
    if kind == "fifo":
        path = work / "in" / "pipe.binary"
        os.mkfifo(path)
    elif kind == "char device":
        path = Path("/dev/zero")
    else:
        path = work / "in" / "empty.d"
        path.mkdir()
    word = "unrecognised" if kind.startswith("folder") else "not a regular file"
    refused(["info", str(path)], capsys, work, words=(str(path), word))
    refused(["eval", "lambert", "--in", str(path), "-o", "f.npz"], capsys, work, words=(str(path),))


# -- eval / directions inputs -------------------------------------------------------------
DIRS = {
    "empty": (dict(wi=np.zeros((0, 3)), wo=np.zeros((0, 3))), "no direction pairs"),
    "strings": (dict(wi=np.array(["a", "b"]), wo=np.zeros((2, 3))), "real numbers"),
    "complex": (dict(wi=np.zeros((2, 3), complex), wo=np.zeros((2, 3))), "real numbers"),
    "wrong shape": (dict(wi=np.zeros((2, 3, 1)), wo=np.zeros((2, 3))), "shape"),
    "not unit": (dict(wi=np.ones((4, 3)), wo=np.ones((4, 3))), "unit"),
    "NaN": (dict(wi=np.full((4, 3), np.nan), wo=np.ones((4, 3))), "NaN"),
    "missing wo": (dict(wi=np.zeros((2, 3))), "'wo'"),
}


@pytest.mark.parametrize("case", sorted(DIRS))
def test_eval_bad_directions_file(case, work, capsys):
    arrays, word = DIRS[case]
    np.savez(work / "in" / "d.npz", **arrays)
    refused(["eval", "lambert", "--in", "in/d.npz", "-o", "f.npz"], capsys, work, words=("d.npz", word))


def test_eval_refuses_pickles_and_truncated_archives(work, capsys):
    np.savez(work / "in" / "obj.npz", wi=np.array([object()], dtype=object), wo=np.zeros((1, 3)))
    refused(["eval", "lambert", "--in", "in/obj.npz", "-o", "f.npz"], capsys, work, words=("pickle",))
    wi = np.tile([0.0, 0.0, 1.0], (1000, 1))
    np.savez(work / "in" / "ok.npz", wi=wi, wo=wi)
    (work / "in" / "cut.npz").write_bytes((work / "in" / "ok.npz").read_bytes()[:3000])
    refused(["eval", "lambert", "--in", "in/cut.npz", "-o", "f.npz"], capsys, work, words=("cut.npz",))
    refused(["eval", "lambert", "--in", "in/nothere.npz", "-o", "f.npz"], capsys, work,
            words=("nothere.npz", "no such file"))


@pytest.mark.parametrize("argv,word", [
    (["directions", "-1"], "N -1"), (["directions", "0"], "1..20,000,000"),
    (["directions", "abc"], "not an integer"), (["directions", "1e3"], "not an integer"),
    (["directions", "10**12"], "not an integer"), (["directions", "100000000000"], "1..20,000,000"),
    (["directions", "10", "--seed", "-1"], "--seed -1"), (["directions", "10", "--seed", "x"], "--seed"),
    (["directions", "10", "--method", "sobol"], "uniform, cosine, stratified"),
    (["eval", "lambert", "--pairs", "-5"], "--pairs -5"),
    (["eval", "lambert"], "--in DIRS.npz or --pairs N"),
    (["eval", "lambert", "--pairs", "5", "--in", "x.npz"], "one of them"),
])
def test_bad_counts_and_seeds(argv, word, work, capsys):
    refused(argv + ["-o", "d.npz"], capsys, work, words=(word,))


# -- outputs -----------------------------------------------------------------------------
def _output_cases(work: Path):
    (work / "in" / "afile").write_text("x")
    (work / "in" / "adir").mkdir()
    fifo = work / "in" / "fifo"
    os.mkfifo(fifo)
    return {
        "/dev/full": ("/dev/full", "No space left"),
        "FIFO without reader": (str(fifo), "no process is reading"),
        "existing folder": (str(work / "in" / "adir"), "is a folder"),
        "existing file as folder": (str(work / "in" / "afile" / "x.npz"), "is a file, not a folder"),
        "file as folder, deeper": (str(work / "in" / "afile" / "a" / "b.npz"), "not a folder"),
        "name too long": ("z" * 300 + ".npz", "too long"),
        "path too long": ("z/" * 3000 + "x.npz", "too long"),
        "NUL byte": ("a\0b.npz", "NUL"),
        "cannot create": ("/proc/brdfactor-test/x.npz", "/proc/brdfactor-test/x.npz"),
    }


@pytest.mark.parametrize("command", ["eval", "directions"])
def test_bad_outputs(command, work, capsys):
    for case, (out, word) in _output_cases(work).items():
        argv = (["eval", "lambert", "--pairs", "10", "-o", out] if command == "eval"
                else ["directions", "10", "-o", out])
        line = refused(argv, capsys, work, words=(word,))
        assert ".tmp" not in line and "/.brdfactor-out." not in line, (case, line)
    assert stat.S_ISFIFO(os.stat(work / "in" / "fifo").st_mode)    # still a FIFO
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)               # still a device


def test_dev_null_is_written_through_not_replaced(work, capsys):
    assert main(["eval", "lambert", "--pairs", "10", "-o", "/dev/null"]) == 0
    assert main(["directions", "10", "--out", "/dev/null"]) == 0
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert _listing(work) == {"in"}


def test_fifo_with_a_reader_gets_the_whole_file(work):
    fifo = work / "in" / "f.npz"
    os.mkfifo(fifo)
    # the reader's end is open before the command writes (a `cat` started beside it may
    # not have opened it yet: the write then fails, rightly, as "no process is reading");
    # 7 pairs (< 1 KB) fit in the pipe's buffer, read after the command
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    try:
        assert main(["directions", "7", "-o", str(fifo)]) == 0
        data = os.read(reader, 1 << 20)
    finally:
        os.close(reader)
    (work / "copy.npz").write_bytes(data)
    with np.load(work / "copy.npz", allow_pickle=False) as z:
        assert z["wi"].shape == (7, 3)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


# -- export ------------------------------------------------------------------------------
def test_export_hostile_folders(work, capsys):
    bfac = work / "in" / "g.bfac"
    _bfac(bfac)
    (work / "in" / "afile").write_text("x")
    capsys.readouterr()
    cases = [
        (["--wgsl", "in/afile"], "exists and is not a folder"),
        (["--glsl", "in/afile"], "exists and is not a folder"),
        (["--wgsl", "in/afile/sub"], "in/afile/sub"),
        (["--wgsl", "sh", "--glsl", "sh"], "same folder"),
        (["--wgsl", "sh/", "--glsl", "./sh"], "same folder"),
        (["--wgsl", "w", "--glsl", "g", "--encoding", "linear"], "log8"),
        ([], "nothing to do"),
    ]
    for extra, word in cases:
        refused(["export", str(bfac), *extra], capsys, work, words=(word,))
    refused(["export", "lambert", "--wgsl", "w"], capsys, work, words=("not a factored BRDF",))


def test_export_two_folders_keep_their_own_readme(work, capsys):
    bfac = work / "in" / "g.bfac"
    _bfac(bfac)
    assert main(["export", str(bfac), "--wgsl", "sh/wgsl", "--glsl", "sh/glsl"]) == 0
    assert "brdf_factored.wgsl" in (work / "sh" / "wgsl" / "README.md").read_text()
    assert "brdf_factored.glsl" in (work / "sh" / "glsl" / "README.md").read_text()
    assert main(["export", str(bfac), "-o", "o"]) == 0                  # -o/--out is --wgsl
    assert (work / "o" / "brdf_factored.wgsl").is_file()
    assert not [p for p in work.rglob(".*")], "staging folders left behind"


# -- sources, help ----------------------------------------------------------------------
def test_sources_takes_no_hostile_arguments(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["sources", "--bogus"])
    assert exc.value.code == 2


@pytest.mark.parametrize("command", ["eval", "export", "info", "sources", "directions"])
def test_help_ends_with_examples(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    out = capsys.readouterr().out.rstrip().splitlines()
    i = max(k for k, line in enumerate(out) if line.startswith("examples:"))
    examples = [line for line in out[i + 1:] if line.strip()]
    assert 2 <= len(examples) <= 3 and all(e.strip().startswith("brdfactor ") for e in examples), out[i:]


# -- the real program ---------------------------------------------------------------------
@pytest.mark.parametrize("argv", [
    ["info", LONG], ["eval", LONG, "--pairs", "3", "-o", "f.npz"],
    ["eval", "lambert", "--pairs", "3", "-o", "/dev/full"],
])
def test_real_program_prints_one_line(argv, work):
    r = subprocess.run([sys.executable, "-m", "brdfactor.cli.main", *argv], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert _listing(work) == {"in"}
