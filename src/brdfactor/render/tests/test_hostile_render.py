"""Hostile input to the rendering commands (``render``, ``view``, ``demo``, ``bench render``)
and the meshes, by class of input: each is refused with exit status 2, one line on
stderr, no traceback, no output file, quickly (before any real work)."""
from __future__ import annotations

import signal
import time

import numpy as np
import pytest

from brdfactor.cli.main import main

#: seconds any refusal may take (they come before any real work)
BOUND_S = 20.0


@pytest.fixture
def bounded():
    """Fail (instead of hanging) when a command runs past BOUND_S."""
    def on_alarm(signum, frame):
        raise TimeoutError(f"command still running after {BOUND_S} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, BOUND_S)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _garbage(tmp_path):
    rng = np.random.default_rng(0)
    files = {}
    for ext in ("obj", "ply", "stl", "off", "glb", "gltf"):
        p = tmp_path / "in" / f"random.{ext}"
        p.parent.mkdir(exist_ok=True)
        p.write_bytes(rng.integers(0, 256, 4000, dtype=np.uint8).tobytes())
        files[ext] = p
    files["latin1"] = tmp_path / "in" / "latin1.obj"
    files["latin1"].write_bytes("# caf\xe9\nv 0 0 0\n".encode("latin-1"))
    files["trunc"] = tmp_path / "in" / "trunc.ply"
    files["trunc"].write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n")
    files["huge"] = tmp_path / "in" / "huge.obj"
    files["huge"].write_text("v 1e300 0 0\nv -1e300 0 0\nv 0 1e300 0\nf 1 2 3\n")
    files["badidx"] = tmp_path / "in" / "badidx.obj"
    files["badidx"].write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    files["gltf_ref"] = tmp_path / "in" / "ref.gltf"
    files["gltf_ref"].write_text('{"asset":{"version":"2.0"},"buffers":[{"uri":"missing.bin","byteLength":9}]}')
    (tmp_path / "in" / "folder.obj").mkdir()
    files["folder"] = tmp_path / "in" / "folder.obj"
    (tmp_path / "in" / "afile").write_text("x")
    (tmp_path / "in" / "adir.png").mkdir()
    return files


#: class -> list of (extra argv for `render lambert --size 32x24 -o OUT`, words in the error)
RENDER_CASES = {
    "out-of-bounds meshes": [
        (["--mesh", "sphere:res=100000"], "limit is 2,000,000"),
        (["--mesh", "teapot@1000000000"], "1..2,000,000"),
        (["--mesh", "teapot@-5"], "out of range"),
        (["--mesh", "venus@0"], "out of range"),
        (["--mesh", "knot:res=2000"], "limit"),
        (["--mesh", "knot:p=1000"], "within 1..64"),
        (["--mesh", "sphere:res=1"], ">= 2"),
        (["--mesh", "sphere:res=8,res=9"], "twice"),
        (["--mesh", "torus:res=1e9"], "integer"),
        (["--mesh", "sphere@"], "triangle count"),
        (["--mesh", ""], "empty mesh spec"),
        (["--mesh", "x" * 5000], "unknown mesh"),
        (["--mesh", "x" * 5000 + ".obj"], "file name"),
    ],
    "garbage mesh files": [
        (["--mesh", "{obj}"], "OBJ files are text"),
        (["--mesh", "{off}"], "OFF files are text"),
        (["--mesh", "{gltf}"], "GLTF files are text"),
        (["--mesh", "{ply}"], "cannot read as a PLY mesh"),
        (["--mesh", "{stl}"], "cannot read as a STL mesh"),
        (["--mesh", "{glb}"], "cannot read as a GLB mesh"),
        (["--mesh", "{latin1}"], "not UTF-8"),
        (["--mesh", "{trunc}"], "truncated"),
        (["--mesh", "{huge}"], "{huge}"),
        (["--mesh", "{badidx}"], "{badidx}"),
        (["--mesh", "{gltf_ref}"], "missing file"),
        (["--mesh", "{folder}"], "not a file"),
        (["--mesh", "{tmp}/in/none.obj"], "no such file"),
        (["--mesh", "{tmp}/in/mesh.xyz"], "unknown mesh"),
    ],
    "bad sizes": [
        (["--size", "0x0"], "--size"), (["--size", "100000x100000"], "--size"),
        (["--size=-5x10"], "--size"), (["--size", "nanxnan"], "--size"), (["--size", "1e3x10"], "--size"),
        (["--size", "8192x8192"], "pixels"), (["--size", "640"], "WIDTHxHEIGHT"),
    ],
    "bad lights": [
        (["--light", "dir:nan,0,1"], "finite"), (["--light", "dir:inf,0,1"], "finite"),
        (["--light", "dir:0,0,0"], "zero"), (["--light", "dir:1e-320,0,0"], "zero"),
        (["--light", "point:1e308,0,0"], "within"), (["--light", "dir:1,1,1:1e308"], "within"),
        (["--light", "dir:1,1,1:-1"], ">= 0"), (["--light", ""], "--light"), (["--light", "sun:0,0,1"], "--light"),
        (["--light", "dir:1,2"], "--light"),
    ],
    "bad cameras": [
        (["--camera", "0,0,1e308"], "within"), (["--camera", "eye=0,0,1e308"], "within"),
        (["--camera", "0,0,1e-300"], "eye equals target"), (["--camera", "eye=0,0,3 up=0,0,0"], "parallel"),
        (["--camera", "eye=0,0,3 fov=1e-30"], "fov"), (["--camera", "0,0,3,180"], "fov"),
        (["--camera", ""], "--camera"), (["--camera", "fov"], "--camera"), (["--camera", "auto:0,90"], "elevation"),
        (["--camera", "auto:"], "auto:AZIMUTH"), (["--camera", "automatic"], "auto"),
        (["--camera", "auto:nan,0"], "finite"), (["--camera", "zoom=3"], "unknown key"),
    ],
    "bad exposures and formats": [
        (["--exposure", "nan"], "--exposure"), (["--exposure", "inf"], "--exposure"),
        (["--exposure", "0"], "--exposure"), (["--exposure", "-1"], "--exposure"),
        (["--exposure", "1e308"], "--exposure"), (["--exposure", "abc"], "--exposure"),
        (["--tonemap", "bogus"], "--tonemap"), (["--texture-format", "bogus"], "--texture-format"),
    ],
    "bad outputs": [
        (["-o", "{tmp}/in/adir.png"], "folder"), (["-o", "{tmp}/in/afile/o.png"], "not a folder"),
        (["-o", ""], ".png"), (["-o", "{tmp}/out/o.jpg"], ".png"), (["-o", "{tmp}/out/" + "a" * 300 + ".png"], "long"),
        (["-o", "{tmp}/out/"], ".png"),
    ],
    "bad sources": [
        (["--compare-exact", "nosuch"], "unknown model"), (["--compare-exact", "{obj}"], "{obj}"),
        (["--compare-exact", "{tmp}/in/none.bfac"], "none.bfac"),
        (["--compare-exact", "{tmp}/in/" + "y" * 5000], "too long"),
    ],
}


def _fill(argv, tmp_path, files):
    subst = {k: str(v) for k, v in files.items()}
    subst["tmp"] = str(tmp_path)
    return [a.format(**subst) if "{" in a else a for a in argv]


def _check_refused(capsys, tmp_path, rc, words, t0):
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.startswith("brdfactor"), err
    assert words in err, err
    out = tmp_path / "out"
    assert not out.exists() or list(out.iterdir()) == []  # no partial output
    assert time.perf_counter() - t0 < BOUND_S


@pytest.mark.parametrize("cls, k", [(c, k) for c, cases in RENDER_CASES.items() for k in range(len(cases))])
def test_render_refuses(tmp_path, capsys, bounded, cls, k):
    files = _garbage(tmp_path)
    extra, words = RENDER_CASES[cls][k]
    argv = ["render", "lambert", "--size", "32x24", "-o", str(tmp_path / "out" / "o.png")]
    extra = _fill(extra, tmp_path, files)
    words = _fill([words], tmp_path, files)[0]
    t0 = time.perf_counter()
    try:
        rc = main(argv + extra)
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    _check_refused(capsys, tmp_path, rc, words, t0)


OTHER_CASES = [
    (["demo", "-o", "{tmp}/out/d", "--size", "0x0"], "--size"),
    (["demo", "-o", "{tmp}/in/afile/d"], "not a folder"),
    (["demo", "-o", "{tmp}/out/d", "--mesh", "teapot@1000000000"], "1..2,000,000"),
    (["demo", "-o", "{tmp}/out/d", "--mesh", "{obj}"], "OBJ files are text"),
    (["demo", "-o", "{tmp}/out/d", "--lam", "abc"], "--lam"),
    (["demo", "-o", "{tmp}/out/d", "--exposure", "nan"], "--exposure"),
    (["demo", "-o", "{tmp}/out/d", "--material", "nosuch"], "unknown model"),
    (["view", "lambert", "--size", "big"], "--size"),
    (["view", "lambert", "--frames", "-1"], "--frames"),
    (["view", "lambert", "--frames", "1000000000"], "--frames"),
    (["view", "lambert", "--lights", "0"], "--lights"),
    (["view", "lambert", "--lights", "x"], "--lights"),
    (["view", "lambert", "--exposure", "inf"], "--exposure"),
    (["view", "lambert", "-o", "{tmp}/out/s.png"], "--frames"),
    (["view", "lambert", "--frames", "2", "-o", "{tmp}/in/adir.png"], "folder"),
    (["bench", "render", "--size", "0x0"], "--size"),
    (["bench", "render", "--frames", "0"], "--frames"),
    (["bench", "render", "--frames", "abc"], "--frames"),
    (["bench", "render", "--lights", "1000"], "--lights"),
    (["bench", "render", "--mesh", "sphere:res=100000"], "limit"),
    (["bench", "render", "--mesh", "{ply}"], "PLY"),
    (["bench", "render", "--factors", "lambert"], "not a factored BRDF"),
    (["bench", "render", "-o", "{tmp}/in/adir.png"], "folder"),
]


@pytest.mark.parametrize("k", range(len(OTHER_CASES)))
def test_demo_view_bench_refuse(tmp_path, capsys, bounded, k, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)  # view must refuse before opening a window
    files = _garbage(tmp_path)
    argv, words = OTHER_CASES[k]
    argv = _fill(argv, tmp_path, files)
    t0 = time.perf_counter()
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    _check_refused(capsys, tmp_path, rc, words, t0)


def test_every_command_help_ends_with_examples(capsys):
    for argv in (["render"], ["view"], ["demo"], ["bench"], ["bench", "render"]):
        with pytest.raises(SystemExit):
            main(argv + ["--help"])
        text = capsys.readouterr().out
        tail = text[text.rindex("examples:"):].strip().splitlines()
        assert 3 <= len(tail) <= 4 and all(line.strip().startswith("brdfactor ") for line in tail[1:])


def test_output_option_spellings(tmp_path):
    """-o/--out everywhere; the old spellings (--screenshot, --json) are kept."""
    from brdfactor.cli.main import build_parser

    p = build_parser()
    a = p.parse_args(["render", "lambert", "--out", "x.png"])
    assert a.out == "x.png"
    assert p.parse_args(["view", "f", "-o", "s.png"]).screenshot == "s.png"
    assert p.parse_args(["view", "f", "--screenshot", "s.png"]).screenshot == "s.png"
    assert p.parse_args(["bench", "render", "-o", "b.json"]).json == "b.json"
    assert p.parse_args(["bench", "render", "--json", "b.json"]).json == "b.json"
    assert p.parse_args(["demo", "--out", "d"]).out == "d"
    assert p.parse_args(["demo", "--quiet"]).no_progress and p.parse_args(["render", "x", "-o", "x.png",
                                                                            "--no-progress"]).no_progress


def test_same_mesh_name_same_mesh_everywhere():
    from brdfactor.cli import demo
    from brdfactor.render.meshes import BUILTIN, get_mesh, teapot

    assert demo.DEMO_MESH == "teapot"
    assert get_mesh("teapot").n_triangles == teapot().n_triangles == BUILTIN["teapot"].count() == 16256
    for name, entry in BUILTIN.items():
        assert get_mesh(name).n_triangles == entry.count()
