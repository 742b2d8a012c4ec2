"""The 2001 factor database (Sh media layout): the satin, the database layout, export."""
from __future__ import annotations

import contextlib
import io
import json
import math
import shutil

import numpy as np
import pytest
from PIL import Image

from brdfactor.directions import sample_pairs
from brdfactor.errors import FileFormatError, InputError
from brdfactor.factor.io import export_2001
from brdfactor.factor.model import FactoredBRDF
from brdfactor.formats.shmedia2001 import ShmediaBRDF, open_shmedia, open_txt
from brdfactor.registry import detect_format, open_source
from brdfactor.testing import TOL, shared_path


def _satin_dir():
    return shared_path("shmedia-satin")


def _sh_lookup(img, w):
    """Sh's parabolic_norm and a GL bilinear clamp-to-edge lookup, written out by hand:
    s = ((7/8)x + z + 1) / (2(z+1)) along a PNG row, t likewise from y down the rows."""
    x, y, z = w
    s = ((7.0 / 8.0) * x + z + 1) / (2 * (z + 1))
    t = ((7.0 / 8.0) * y + z + 1) / (2 * (z + 1))
    hgt, wid = img.shape[:2]
    u, v = s * wid - 0.5, t * hgt - 0.5
    i0, j0 = math.floor(u), math.floor(v)
    a, b = u - i0, v - j0
    cl = lambda k, n: min(max(k, 0), n - 1)  # noqa: E731
    val = 0.0
    for di, wa in ((0, 1 - a), (1, a)):
        for dj, wb in ((0, 1 - b), (1, b)):
            val += wa * wb * img[cl(j0 + dj, hgt), cl(i0 + di, wid)] / 255.0
    return val


def test_satin_matches_sh_shader_by_hand():
    d = _satin_dir()
    src = open_source(d)
    assert detect_format(d).name == "shmedia"
    assert isinstance(src, FactoredBRDF) and src.layout.name == "pqp"
    p = np.asarray(Image.open(d / "satinp.png"))[..., 0].astype(float)
    q = np.asarray(Image.open(d / "satinq.png"))[..., 0].astype(float)
    alpha = float((d / "alpha").read_text().split()[0])
    wi, wo = sample_pairs(200, seed=5)
    f = src.eval(wi, wo)
    for k in range(len(wi)):
        h = (wi[k] + wo[k]) / np.linalg.norm(wi[k] + wo[k])
        ref = alpha * _sh_lookup(p, wi[k]) * _sh_lookup(q, h) * _sh_lookup(p, wo[k])
        assert f[k, 0] == pytest.approx(ref, rel=1e-12)
    assert np.all(f[:, 0] == f[:, 1]) and np.all(f[:, 1] == f[:, 2])  # satin is grey


def test_satin_properties():
    src = open_source(_satin_dir())
    p, q = src.textures
    assert p.max() <= 1.0 and q.max() <= 1.0 and p.min() > 0 and q.min() > 0
    wi, wo = sample_pairs(4000, seed=2)
    f = src.eval(wi, wo)
    assert np.all(f > 0)
    # reciprocity of p·q·p
    np.testing.assert_allclose(src.eval(wo, wi), f, rtol=TOL["reciprocity"])
    # anisotropy: rotating both directions by 90° about the normal changes f
    rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    g = src.eval(wi @ rz.T, wo @ rz.T)
    assert np.median(np.abs(g - f) / f) > 0.1
    # ... while the satin is mirror-symmetric (why its row order cannot be told from it)
    my = np.diag([1.0, -1.0, 1.0])
    m = src.eval(wi @ my, wo @ my)
    assert np.max(np.abs(m - f) / f) < 0.05


def test_sh_frame_flips_rows():
    src = open_shmedia(_satin_dir())
    shf = open_shmedia(_satin_dir(), sh_frame=True)
    wi, wo = sample_pairs(500, seed=4)
    my = np.diag([1.0, -1.0, 1.0])
    np.testing.assert_allclose(shf.eval(wi, wo), src.eval(wi @ my, wo @ my), rtol=1e-12)


def _write_material(folder, name="mat", flag=0, alpha="0.5 0.25 0.125", size=16, q_size=None,
                    extra_line="2.74", seed=0):
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.txt").write_text(f"Test {name}\n{flag}\n{alpha}\n{extra_line}\n")
    n_tex = {0: 2, 1: 3, 2: 1}[flag]
    for k in range(n_tex):
        n = q_size if (k == 1 and q_size) else size
        Image.fromarray(rng.integers(1, 256, (n, n, 3), dtype=np.uint8)).save(folder / f"{name}_{k}.png")
    return folder / f"{name}.txt"


def test_database_layout_flag0(tmp_path):
    txt = _write_material(tmp_path / "db")
    src = open_source(txt)
    assert detect_format(txt).name == "shmedia"
    np.testing.assert_array_equal(src.alpha, [0.5, 0.25, 0.125])
    assert src.name == "Test mat" and src.meta["line4"] == 2.74 and src.meta["type_flag"] == 0
    p = np.asarray(Image.open(tmp_path / "db" / "mat_0.png")) / 255.0
    np.testing.assert_array_equal(src.textures[0], p)
    # the folder opens too (one material), and by member
    assert open_source(tmp_path / "db").name == "Test mat"
    assert open_source(f"{tmp_path / 'db'}#mat").name == "Test mat"


def test_database_layout_flags_1_and_2(tmp_path):
    t1 = _write_material(tmp_path / "a", name="spec1", flag=1)
    m1 = open_txt(t1)
    assert isinstance(m1, ShmediaBRDF) and m1.specular.shape == (16, 16, 3)
    wi, wo = sample_pairs(300, seed=9)
    base = FactoredBRDF(m1.textures, m1.alpha, "pqp", "parabolic").eval(wi, wo)
    np.testing.assert_array_equal(m1.eval(wi, wo), base)  # weight 0: the product alone
    m1.specular_weight = 0.5
    from brdfactor.directions import half_vector
    from brdfactor.factor.texture import sample_texture
    st = m1.maps[0].forward(half_vector(wi, wo))
    np.testing.assert_allclose(m1.eval(wi, wo), base + 0.5 * sample_texture(m1.specular, st), rtol=1e-12)
    t2 = _write_material(tmp_path / "b", name="spec2", flag=2)
    m2 = open_txt(t2)
    assert m2.layout.n_textures == 1 and m2.layout.factors == (("h", 0),)
    np.testing.assert_allclose(m2.eval(wi, wo), m2.alpha * sample_texture(m2.textures[0], st), rtol=1e-12)


@pytest.mark.parametrize("kw, msg", [
    ({"alpha": "0.5 0 0.1"}, "positive"),
    ({"alpha": "0.5 -1 0.1"}, "positive"),
    ({"alpha": "0.5 0.1"}, "line 3"),
    ({"flag": 7}, "type flag"),
    ({"q_size": 8}, "expected 16×16"),
    ({"extra_line": "abc"}, "line 4"),
])
def test_database_layout_errors(tmp_path, kw, msg):
    flag = kw.pop("flag", 0)
    if flag == 7:
        txt = _write_material(tmp_path, **kw)
        txt.write_text("x\n7\n1 1 1\n1\n")
    else:
        txt = _write_material(tmp_path, flag=flag, **kw)
    with pytest.raises(FileFormatError, match=msg):
        open_txt(txt)


def test_missing_files(tmp_path):
    txt = _write_material(tmp_path / "m")
    (tmp_path / "m" / "mat_1.png").unlink()
    with pytest.raises(FileFormatError, match="missing texture"):
        open_txt(txt)
    sat = tmp_path / "satin"
    shutil.copytree(_satin_dir(), sat)
    (sat / "alpha").unlink()
    with pytest.raises(FileFormatError):
        open_shmedia(sat)
    shutil.copy(_satin_dir() / "alpha", sat / "alpha")
    (sat / "alpha").chmod(0o644)
    (sat / "alpha").write_text("0.7\n-0.7\n0.7\n")
    with pytest.raises(FileFormatError, match="positive"):
        open_shmedia(sat)
    (sat / "alpha").write_text("0.7\n0.7\n0.7\n")
    (sat / "satinq.png").chmod(0o644)
    (sat / "satinq.png").write_bytes(b"not a png")
    with pytest.raises(FileFormatError, match="PNG"):
        open_shmedia(sat)


def test_export_2001_reads_back(tmp_path):
    rng = np.random.default_rng(1)
    p = rng.uniform(0.05, 1.0, (16, 16, 3))
    q = rng.uniform(0.05, 1.0, (16, 16, 3))
    fac = FactoredBRDF([p, q], [0.3, 0.2, 0.1], meta={"lam": 0.1}, name="planted")
    files = export_2001(fac, tmp_path / "out", "planted")
    assert [f.name for f in files] == ["planted_0.png", "planted_1.png", "planted.txt"]
    back = open_source(files[-1])
    wi, wo = sample_pairs(2000, seed=8)
    np.testing.assert_allclose(back.eval(wi, wo), fac.eval(wi, wo, quantize=8), rtol=1e-12)
    # and within 8-bit quantisation of the float model
    np.testing.assert_allclose(back.eval(wi, wo), fac.eval(wi, wo), rtol=3 * 0.5 / 255 / 0.05)
    # textures above 1 are rescaled, the scale folded into alpha: same product
    big = FactoredBRDF([2.0 * p, 3.0 * q], [0.3, 0.2, 0.1])
    b2 = open_source(export_2001(big, tmp_path / "big", "big")[-1])
    np.testing.assert_allclose(b2.alpha, big.alpha * (2 * p.max()) ** 2 * (3 * q.max()), rtol=1e-12)
    np.testing.assert_allclose(b2.eval(wi, wo), big.eval(wi, wo), rtol=3 * 0.5 / 255 / 0.05)
    # the database renders linear lookups: a log-interpolated model is refused, nothing written
    log = FactoredBRDF([p, q], [0.3, 0.2, 0.1], interpolation="log")
    with pytest.raises(InputError, match="linear"):
        export_2001(log, tmp_path / "log", "log")
    assert not (tmp_path / "log" / "log.txt").exists()


def test_export_2001_satin_roundtrip_exact(tmp_path):
    src = open_source(_satin_dir())
    export_2001(src, tmp_path, "satin")
    back = open_txt(tmp_path / "satin.txt")
    for a, b in zip(src.textures, back.textures):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(back.alpha, src.alpha)


def test_export_2001_refuses_other_models(tmp_path):
    p = np.full((8, 8, 3), 0.5)
    with pytest.raises(InputError, match="p·q·p"):
        export_2001(FactoredBRDF([p, p, p], 1.0, layout="pqr"), tmp_path, "x")
    with pytest.raises(InputError, match="parabolic"):
        export_2001(FactoredBRDF([p, p], 1.0, maps="concentric"), tmp_path, "x")
    with pytest.raises(InputError, match="name"):
        export_2001(FactoredBRDF([p, p], 1.0), tmp_path, "../x")
    assert list(tmp_path.iterdir()) == []


def test_info_cli_on_satin():
    from brdfactor.cli.main import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["info", str(_satin_dir())]) == 0
    text = out.getvalue()
    assert "pqp" in text and "32×32" in text and "shmedia" in text
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["info", str(_satin_dir()), "--json"]) == 0
    d = json.loads(out.getvalue())
    assert d["format"] == "shmedia" and d["resolutions"] == [[32, 32], [32, 32]]
    assert d["alpha"] == [0.762367] * 3 and d["reciprocal"] is True


def test_satin_axes_agree_with_poulin_fournier():
    """Evidence for s ↔ columns ↔ x: the database satin read as is correlates (in log)
    with a Poulin–Fournier satin whose fibres run along x, and anti-correlates with it
    rotated by 90° (a transposed reading would reverse that)."""
    from brdfactor.registry import presets

    if "satin" not in presets():
        pytest.skip("no Poulin-Fournier 'satin' preset registered")
    sh, pf = open_source(_satin_dir()), open_source("satin")
    wi, wo = sample_pairs(8000, seed=0)
    ok = (wi[:, 2] > 0.1) & (wo[:, 2] > 0.1)
    wi, wo = wi[ok], wo[ok]
    rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    a = np.log(sh.eval(wi, wo)[:, 0])
    b = np.log(np.maximum(pf.eval(wi, wo)[:, 0], 1e-12))
    c = np.log(np.maximum(pf.eval(wi @ rz.T, wo @ rz.T)[:, 0], 1e-12))
    assert np.corrcoef(a, b)[0, 1] > 0.4 > 0 > np.corrcoef(a, c)[0, 1]
