"""The ``.bfac`` factor file: exact round trips, validation, atomic writes, ``info``."""
from __future__ import annotations

import contextlib
import io
import json
import struct
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfactor.directions import sample_pairs
from brdfactor.errors import FileFormatError, InputError
from brdfactor.factor import io as fio
from brdfactor.factor.model import FactoredBRDF
from brdfactor.registry import detect_format, open_source


def _model(layout="pqp", maps="parabolic", seed=0, shapes=((16, 16), (24, 20), (8, 12))):
    rng = np.random.default_rng(seed)
    from brdfactor.factor.layouts import get_layout
    n = get_layout(layout).n_textures
    tex = [np.exp(rng.normal(size=(h, w, 3))) for h, w in shapes[:n]]
    meta = {"lam": 0.125, "solver": "lsqr", "errors": {"rel_rms": 0.031, "per_channel": [0.1, 0.2, 0.3]},
            "times": {"fit_s": 1.5}, "note": "ünïcode ok", "flag": True, "none": None}
    return FactoredBRDF(tex, rng.uniform(0.1, 3, 3), layout=layout, maps=maps, meta=meta,
                        name="planted model")


@pytest.fixture(scope="module")
def good_bytes():
    return fio.to_bytes(_model())


def _same(a: FactoredBRDF, b: FactoredBRDF):
    assert len(a.textures) == len(b.textures)
    for s, t in zip(a.textures, b.textures):
        assert s.dtype == t.dtype == np.float64 and s.shape == t.shape
        assert s.tobytes() == t.tobytes()  # bit for bit
    assert a.alpha.tobytes() == b.alpha.tobytes()
    assert a.layout == b.layout and a.maps == b.maps and a.name == b.name
    assert a.interpolation == b.interpolation


@pytest.mark.parametrize("layout, maps", [
    ("pqp", "parabolic"), ("pqr", ["parabolic:shrink=1", "concentric", "orthographic:shrink=0.9"]),
    ("hd", "concentric"), ("pqpd", "parabolic:shrink=0.8125"), ("pp", "orthographic"),
])
def test_roundtrip_exact(tmp_path, layout, maps):
    fac = _model(layout, maps)
    path = fac.save(tmp_path / "m.bfac")  # the FactoredBRDF.save convenience
    back = fio.load(path)
    _same(fac, back)
    assert back.meta == fac.meta
    wi, wo = sample_pairs(500, seed=1)
    assert np.array_equal(back.eval(wi, wo), fac.eval(wi, wo))
    # and through the registry
    assert detect_format(path).name == "bfac"
    _same(fac, open_source(path))


def test_interpolation_is_stored_and_files_without_it_are_linear(tmp_path, good_bytes):
    fac = _model()
    log = FactoredBRDF(fac.textures, fac.alpha, fac.layout, fac.maps, name="log", interpolation="log")
    back = fio.load(log.save(tmp_path / "log.bfac"))
    assert back.interpolation == "log" and back.storage_8bit == "log8"
    wi, wo = sample_pairs(300, seed=2)
    assert np.array_equal(back.eval(wi, wo), log.eval(wi, wo))
    assert not np.allclose(back.eval(wi, wo), fac.eval(wi, wo))  # it is a different model
    # brdfactor 0.1 files had no "interpolation" key: they load as linear
    hlen = struct.unpack_from("<I", good_bytes, 14)[0]
    hdr = json.loads(good_bytes[22:22 + hlen])
    hdr.pop("interpolation")
    assert fio.from_bytes(_rebuild(hdr, good_bytes[22 + hlen:])).interpolation == "linear"
    hdr["interpolation"] = "cubic"
    with pytest.raises(FileFormatError, match="interpolation"):
        fio.from_bytes(_rebuild(hdr, good_bytes[22 + hlen:]))


def test_roundtrip_compressed_and_float32(tmp_path):
    fac = _model()
    _same(fac, fio.load(fio.save(fac, tmp_path / "z.bfac", compress=True)))
    f32 = fio.load(fio.save(fac, tmp_path / "f.bfac", dtype="float32"))
    for s, t in zip(fac.textures, f32.textures):
        assert np.array_equal(t, s.astype(np.float32).astype(np.float64))


def test_meta_numpy_and_nonfinite(tmp_path):
    fac = _model()
    fac.meta = {"arr": np.arange(3), "x": np.float32(0.5), "bad": float("nan"), "t": (1, 2),
                "p": tmp_path}
    back = fio.load(fac.save(tmp_path / "m.bfac"))
    assert back.meta == {"arr": [0, 1, 2], "x": 0.5, "bad": "NaN", "t": [1, 2], "p": str(tmp_path)}


def test_layout_of_header(good_bytes):
    magic, version, flags, hlen, hcrc = struct.unpack_from("<10sHHII", good_bytes)
    assert magic == b"BRDFACTOR\0" and version == 1 and flags == 0
    hb = good_bytes[22:22 + hlen]
    assert zlib.crc32(hb) == hcrc
    hdr = json.loads(hb)
    assert hdr["format"] == "brdfactor.factor" and hdr["layout"]["name"] == "pqp"
    sizes = [e["nbytes"] for e in hdr["textures"]]
    assert sizes == [16 * 16 * 3 * 8, 24 * 20 * 3 * 8]
    assert len(good_bytes) == 22 + hlen + sum(sizes)


def _refused(data):
    with pytest.raises(FileFormatError):
        fio.from_bytes(data)


def test_wrong_version_truncated_trailing(good_bytes):
    bad = bytearray(good_bytes)
    bad[10:12] = struct.pack("<H", 2)
    with pytest.raises(FileFormatError, match="version 2"):
        fio.from_bytes(bytes(bad))
    for n in (0, 5, 21, 22, 100, len(good_bytes) // 2, len(good_bytes) - 1):
        _refused(good_bytes[:n])
    with pytest.raises(FileFormatError, match="trailing"):
        fio.from_bytes(good_bytes + b"\0")


def _rebuild(hdr, payload):
    hb = json.dumps(hdr).encode()
    return struct.pack("<10sHHII", b"BRDFACTOR\0", 1, 0, len(hb), zlib.crc32(hb)) + hb + payload


def test_header_consistency_checked(good_bytes):
    hlen = struct.unpack_from("<I", good_bytes, 14)[0]
    hdr = json.loads(good_bytes[22:22 + hlen])
    payload = good_bytes[22 + hlen:]
    assert isinstance(fio.from_bytes(_rebuild(hdr, payload)), FactoredBRDF)
    cases = [
        ("shape", lambda h: h["textures"][0].__setitem__("shape", [16, 8, 3])),
        ("dtype", lambda h: h["textures"][0].__setitem__("dtype", "<i4")),
        ("alpha", lambda h: h.__setitem__("alpha", [1.0, -1.0, 1.0])),
        ("alpha", lambda h: h.__setitem__("alpha", [1.0, 1.0])),
        ("maps", lambda h: h.__setitem__("maps", ["parabolic"])),
        ("map", lambda h: h.__setitem__("maps", ["bogus", "parabolic"])),
        ("textures", lambda h: h["textures"].pop()),
        ("layout", lambda h: h.__setitem__("layout", {"name": "x"})),
        ("lacks", lambda h: h.pop("meta")),
    ]
    for what, edit in cases:
        h = json.loads(json.dumps(hdr))
        edit(h)
        with pytest.raises(FileFormatError):
            fio.from_bytes(_rebuild(h, payload))
    # a NaN / negative texel written by someone else is refused on load
    t = np.frombuffer(payload[:hdr["textures"][0]["nbytes"]], "<f8").copy()
    for v in (np.nan, -1.0):
        t2 = t.copy()
        t2[5] = v
        h = json.loads(json.dumps(hdr))
        p2 = t2.tobytes() + payload[len(t2.tobytes()):]
        h["textures"][0]["crc32"] = zlib.crc32(t2.tobytes())
        with pytest.raises(FileFormatError, match="non-finite|negative"):
            fio.from_bytes(_rebuild(h, p2))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(pos=st.integers(min_value=0), xor=st.integers(min_value=1, max_value=255))
def test_fuzz_any_byte_corruption_refused(good_bytes, pos, xor):
    bad = bytearray(good_bytes)
    bad[pos % len(bad)] ^= xor
    _refused(bytes(bad))


@settings(max_examples=100, deadline=None)
@given(data=st.binary(max_size=4000), with_magic=st.booleans())
def test_fuzz_random_bytes_refused(data, with_magic):
    _refused((b"BRDFACTOR\0" + data) if with_magic else data)


def test_save_refuses_bad_models_and_leaves_no_file(tmp_path):
    fac = _model()
    fac.textures[0][3, 4, 1] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        fac.save(tmp_path / "nan.bfac")
    fac = _model()
    fac.textures[1][0, 0, 0] = -0.5
    with pytest.raises(InputError, match="negative"):
        fio.save(fac, tmp_path / "neg.bfac")
    fac = _model()
    fac.alpha[2] = 0.0
    with pytest.raises(InputError, match="alpha"):
        fio.save(fac, tmp_path / "alpha.bfac")
    assert list(tmp_path.iterdir()) == []  # no output, no temporary file


def test_save_is_atomic_over_existing_file(tmp_path):
    path = tmp_path / "m.bfac"
    good = _model(seed=1)
    good.save(path)
    before = path.read_bytes()
    bad = _model(seed=2)
    bad.textures[0][0, 0, 0] = np.inf
    with pytest.raises(InputError):
        bad.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.bfac"]


def test_load_errors_name_the_file(tmp_path):
    p = tmp_path / "x.bfac"
    with pytest.raises(FileFormatError, match="no such file"):
        fio.load(p)
    p.write_bytes(b"BRDFACTOR\0" + b"\x01\x00")
    with pytest.raises(FileFormatError, match=str(p)):
        fio.load(p)


def test_info_cli_on_factor_file(tmp_path):
    from brdfactor.cli.main import main

    path = _model().save(tmp_path / "m.bfac")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["info", str(path)]) == 0
    text = out.getvalue()
    assert "bfac" in text and "p(wi) · q(h) · p(wo)" in text and "p 16×16, q 20×24" in text
    assert "lam" in text and "errors.rel_rms" in text and "times.fit_s" in text
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["info", str(path), "--json"]) == 0
    d = json.loads(out.getvalue())
    assert d["format"] == "bfac" and d["layout"]["name"] == "pqp"
    assert d["resolutions"] == [[16, 16], [24, 20]] and d["meta"]["solver"] == "lsqr"
    assert d["file_bytes"] == path.stat().st_size
    err = io.StringIO()
    (tmp_path / "bad.bfac").write_bytes(b"BRDFACTOR\0garbage")
    with contextlib.redirect_stderr(err):
        assert main(["info", str(tmp_path / "bad.bfac")]) == 2
    assert "bad.bfac" in err.getvalue()


def test_a_sum_with_kd_round_trips_as_version_2_and_a_product_stays_version_1(tmp_path):
    from brdfactor.factor.bfac import PREFIX, VERSION, VERSION_SUM

    from .test_model import _planted_sum

    save, load, from_bytes, to_bytes = fio.save, fio.load, fio.from_bytes, fio.to_bytes

    fac = _planted_sum()
    path = save(fac, tmp_path / "sum.bfac")
    data = path.read_bytes()
    assert PREFIX.unpack_from(data, 0)[1] == VERSION_SUM
    back = load(path)
    assert back.layout == fac.layout and np.array_equal(back.alphas, fac.alphas) and np.array_equal(back.kd, fac.kd)
    wi, wo = sample_pairs(300, seed=1)
    assert np.array_equal(back.eval(wi, wo), fac.eval(wi, wo))
    plain = FactoredBRDF(fac.textures[:3], fac.alphas[0], "pqpd", fac.maps[:3], interpolation="log")
    assert PREFIX.unpack_from(to_bytes(plain), 0)[1] == VERSION
    # a version-2 header without kd, or a version-1 file of a sum, is refused
    hdr = json.loads(data[PREFIX.size:PREFIX.size + PREFIX.unpack_from(data, 0)[3]])
    del hdr["kd"]
    with pytest.raises(FileFormatError, match="kd must be 3 numbers"):
        from_bytes(_with_header(data, hdr, VERSION_SUM))
    hdr = json.loads(data[PREFIX.size:PREFIX.size + PREFIX.unpack_from(data, 0)[3]])
    hdr["version"] = VERSION
    with pytest.raises(FileFormatError, match="version-2"):
        from_bytes(_with_header(data, hdr, VERSION))


def _with_header(data, hdr, version):
    from brdfactor.factor.bfac import MAGIC, PREFIX

    hlen = PREFIX.unpack_from(data, 0)[3]
    hb = json.dumps(hdr).encode()
    return PREFIX.pack(MAGIC, version, 0, len(hb), zlib.crc32(hb)) + hb + data[PREFIX.size + hlen:]
