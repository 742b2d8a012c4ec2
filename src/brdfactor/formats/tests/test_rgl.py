"""RGL/EPFL reader (formats/rgl2018.py): agreement with Mitsuba 3's ``measured``
plugin, BRDF properties, native samples, the Marginal2D warp, and whole-file validation."""
from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import brdfactor
from brdfactor.directions.sampling import sample_pairs
from brdfactor.errors import FileFormatError
from brdfactor.formats._marginal2d import Marginal2D
from brdfactor.formats._tensor_file import encode_tensor_file, read_tensor_file
from brdfactor.formats.rgl2018 import RGLSource
from brdfactor.testing import TOL, shared_path, unavailable

MATERIALS = ["aurora_white", "cc_green_malachite", "chm_light_blue", "chm_mint", "chm_orange",
             "irid_flake_paint1_fine", "vch_golden_yellow"]


def rgl_path(name):
    return shared_path("rgl", f"{name}_rgb.bsdf")


def _mitsuba():
    """Mitsuba 3 in its scalar RGB variant (the LLVM variants need a matching libLLVM)."""
    try:
        import mitsuba as mi
    except ImportError:
        unavailable("mitsuba is not installed")
    mi.set_variant("scalar_rgb")
    return mi


def mitsuba_f(path, wi, wo):
    """f = Mitsuba's eval(si.wi = wi, wo) / cosθo, clamped at 0 like the reference loader."""
    mi = _mitsuba()
    bsdf = mi.load_dict({"type": "measured", "filename": str(path)})
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    out = np.empty((len(wi), 3))
    for k, (a, b) in enumerate(zip(wi, wo)):
        si.wi = mi.Vector3f(*a)
        out[k] = np.array(bsdf.eval(ctx, si, mi.Vector3f(*b)))
    return np.maximum(out, 0.0) / wo[:, 2:3]


def float32_pairs(n, seed):
    """Random hemisphere pairs exactly representable in float32 (Mitsuba's precision)."""
    wi, wo = sample_pairs(n, seed=seed)
    wi, wo = wi.astype(np.float32).astype(np.float64), wo.astype(np.float32).astype(np.float64)
    return wi, wo


def assert_agrees(ours, ref, min_count):
    significant = ref > 1e-4 * ref.max()
    assert significant.sum() >= min_count
    rel = np.abs(ours - ref)[significant] / ref[significant]
    assert rel.max() < TOL["mitsuba"], f"max rel {rel.max():.3g}, median {np.median(rel):.3g}"
    # where Mitsuba's value is negligible, ours is negligible too
    assert np.all(ours[~significant] <= 2e-4 * ref.max())


# ------------------------------------------------------------------ Mitsuba
@pytest.mark.parametrize("name", MATERIALS)
def test_agrees_with_mitsuba(name):
    path = rgl_path(name)
    src = brdfactor.open_source(path)
    wi, wo = float32_pairs(300, seed=2018)
    assert_agrees(src.eval(wi, wo), mitsuba_f(path, wi, wo), min_count=600)


def _anisotropic_variant(fields, phis):
    """A synthetic anisotropic file built from an isotropic one: per-phi_i shifted vndf,
    scaled rgb, and ndf/sigma rows that differ (so every phi interpolation matters)."""
    g = dict(fields)
    g["phi_i"] = np.asarray(phis, np.float32)
    shifts = [3, 11, 23, 37, 51]
    g["vndf"] = np.concatenate([np.roll(fields["vndf"], shifts[p], axis=2) for p in range(len(phis))])
    g["luminance"] = np.concatenate([fields["luminance"]] * len(phis))
    g["rgb"] = np.concatenate([fields["rgb"] * np.float32(1 + 0.3 * p) for p in range(len(phis))])
    g["ndf"] = fields["ndf"] * np.array([[1.0], [1.7]], np.float32)
    g["sigma"] = fields["sigma"] * np.array([[1.0], [0.8]], np.float32)
    return g


@pytest.mark.parametrize("phis,reduction", [
    (np.linspace(-np.pi, np.pi, 5), 1),
    (np.linspace(-np.pi, 0, 4), 2),
    (np.linspace(-np.pi, -np.pi / 2, 3), 4)])
def test_anisotropic_agrees_with_mitsuba(tmp_path, phis, reduction):
    fields = read_tensor_file(rgl_path("aurora_white"))
    path = tmp_path / "aniso_rgb.bsdf"
    path.write_bytes(encode_tensor_file(_anisotropic_variant(fields, phis)))
    src = brdfactor.open_source(path)
    assert not src.isotropic and src.reduction == reduction
    wi, wo = float32_pairs(400, seed=7)
    assert_agrees(src.eval(wi, wo), mitsuba_f(path, wi, wo), min_count=250)


# --------------------------------------------------------------- properties
@pytest.fixture(scope="module")
def sources():
    return {name: brdfactor.open_source(rgl_path(name)) for name in MATERIALS}


def test_flags_and_info(sources):
    for name, src in sources.items():
        assert isinstance(src, RGLSource)
        assert src.isotropic and src.measured and not src.reciprocal
        assert src.resolution == (48 if "irid" in name else 32)
        assert src.name == f"RGL {name}_rgb"
        info = json.loads(json.dumps(src.info()))
        assert info["format"] == "rgl" and info["samples"] == 8 * src.resolution ** 2
        assert len(info["theta_i_deg"]) == 8 and info["description"]


def test_positive_finite_and_zero_below_horizon(sources):
    rng = np.random.default_rng(3)
    v = rng.normal(size=(4000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    wi, wo = v[:2000], v[2000:]
    below = (wi[:, 2] <= 0) | (wo[:, 2] <= 0)
    for src in sources.values():
        f = src.eval(wi, wo)
        assert np.all(np.isfinite(f)) and np.all(f >= 0)
        assert np.all(f[below] == 0)
        assert np.count_nonzero(f[~below] > 0) > 0.5 * f[~below].size


def test_isotropy(sources):
    wi, wo = sample_pairs(500, seed=11)
    angle = np.random.default_rng(5).uniform(0, 2 * np.pi, 500)
    c, s = np.cos(angle), np.sin(angle)

    def rot(w):
        return np.stack([c * w[:, 0] - s * w[:, 1], s * w[:, 0] + c * w[:, 1], w[:, 2]], axis=1)

    for src in sources.values():
        a, b = src.eval(wi, wo), src.eval(rot(wi), rot(wo))
        np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-12 * a.max())


def test_not_reciprocal(sources):
    # measured data used in its measured orientation: swapping wi and wo changes f
    wi, wo = sample_pairs(300, seed=4)
    src = sources["aurora_white"]
    a, b = src.eval(wi, wo), src.eval(wo, wi)
    assert np.max(np.abs(a - b) / np.maximum(a, b).max()) > 1e-3


def test_samples_are_the_tabulated_values(sources):
    for name, src in sources.items():
        s = src.samples()
        n = src.resolution
        assert len(s) == 8 * n * n
        raw = src._rgb.data.reshape(8, 3, n * n)
        # negative (out-of-gamut) table entries are reported, not dropped or clamped
        assert s.invalid_counts()["negative"] == int(np.count_nonzero(
            (raw < 0).transpose(0, 2, 1).reshape(-1, 3) & (s.wo[:, 2:3] > 0) & (s.wi[:, 2:3] > 1e-9)))
        assert np.all(~s.valid[s.f <= 0])
        assert np.all(s.wi[s.valid.any(axis=1), 2] > 0) and np.all(s.wo[s.valid.any(axis=1), 2] > 0)
        assert np.all(s.weight >= 0) and np.all(s.weight[~s.valid.any(axis=1)] == 0)
        # eval at the sample directions returns the sample values: the forward vndf warp
        # and its inversion agree (excluding the θm = 0 column, where every φm is the
        # same half vector, and cells of zero vndf mass that collapse onto one point)
        col = np.tile(np.arange(n * n) % n, 8)
        ok = s.valid.all(axis=1) & (col > 0)
        f = src.eval(s.wi[ok], s.wo[ok])
        rel = np.max(np.abs(f - s.f[ok]) / s.f[ok], axis=1)
        assert np.mean(rel < TOL["rgl_samples"]) > 0.97, name


def test_eval_speed_smoke(sources):
    # full-size timing is in `brdfactor bench sources`; here only vectorisation sanity
    import time

    wi, wo = sample_pairs(100_000, seed=1)
    t = time.perf_counter()
    sources["chm_mint"].eval(wi, wo)
    assert time.perf_counter() - t < 3.0


# --------------------------------------------------------------- Marginal2D
def test_marginal2d_invert_matches_integrated_density():
    rng = np.random.default_rng(0)
    theta = np.array([0.0, 0.5, 1.2])
    data = rng.random((1, 3, 9, 7)) ** 2
    warp = Marginal2D(data, (np.array([0.0]), theta))
    par = (np.zeros(1), np.array([0.8]))
    # density integrates to 1 over the unit square (trapezoid on a fine grid of eval)
    g = np.linspace(0, 1, 401)
    X, Y = np.meshgrid(g, g, indexing="xy")
    pos = np.stack([X.ravel(), Y.ravel()], axis=1)
    p = warp.eval(pos, (np.zeros(len(pos)), np.full(len(pos), 0.8))).reshape(401, 401)
    assert abs(np.trapezoid(np.trapezoid(p, g, axis=1), g) - 1) < 1e-5
    # invert() is (conditional CDF in x, marginal CDF in y) of that density
    for x, y in [(0.3, 0.2), (0.77, 0.9), (0.05, 0.5)]:
        s, pdf = warp.invert(np.array([[x, y]]), par)
        marg = np.trapezoid(np.trapezoid(p, g, axis=1)[g <= y], g[g <= y])
        row = p[np.argmin(np.abs(g - y))]
        cond = np.trapezoid(row[g <= x], g[g <= x]) / np.trapezoid(row, g)
        assert abs(s[0, 1] - marg) < 1e-4 and abs(s[0, 0] - cond) < 1e-4
        assert pdf[0] == pytest.approx(warp.eval(np.array([[x, y]]), par)[0])


def test_marginal2d_sample_invert_roundtrip():
    rng = np.random.default_rng(1)
    data = rng.random((1, 4, 16, 12)) + 0.01
    warp = Marginal2D(data, (np.array([0.0]), np.array([0.0, 0.4, 0.9, 1.5])))
    u = rng.random((5000, 2))
    par = (np.zeros(5000), rng.uniform(-0.1, 1.6, 5000))
    pos, pdf = warp.sample(u, par)
    back, pdf2 = warp.invert(pos, par)
    assert np.abs(back - u).max() < TOL["warp_roundtrip"]
    np.testing.assert_allclose(pdf2, pdf, rtol=1e-6)
    # samples follow the density: a 4x4 histogram against the density's bin masses
    n, t = 40_000, 0.7
    pos, _ = warp.sample(rng.random((n, 2)), (np.zeros(n), np.full(n, t)))
    h, _, _ = np.histogram2d(pos[:, 1], pos[:, 0], bins=4, range=[[0, 1], [0, 1]])
    g = (np.arange(400) + 0.5) / 400
    X, Y = np.meshgrid(g, g, indexing="xy")
    grid = np.stack([X.ravel(), Y.ravel()], axis=1)
    dens = warp.eval(grid, (np.zeros(len(grid)), np.full(len(grid), t))).reshape(400, 400)
    mass = dens.reshape(4, 100, 4, 100).sum(axis=(1, 3)) / 400 ** 2
    assert abs(mass.sum() - 1) < 1e-4
    assert np.all(np.abs(h / n - mass) < 5 * np.sqrt(mass * (1 - mass) / n) + 1e-4)


# --------------------------------------------------------------- validation
def _fields():
    return dict(read_tensor_file(rgl_path("aurora_white")))


def _write(tmp_path, fields, name="bad_rgb.bsdf"):
    p = tmp_path / name
    p.write_bytes(encode_tensor_file(fields))
    return p


def test_open_source_sniffs_by_content(tmp_path):
    p = tmp_path / "no_extension"
    p.write_bytes(rgl_path("chm_orange").read_bytes())
    assert isinstance(brdfactor.open_source(p), RGLSource)
    with pytest.raises(FileFormatError, match="one material"):
        brdfactor.open_source(f"{p}#3")


def test_truncated_file(tmp_path):
    data = rgl_path("aurora_white").read_bytes()
    for cut in (5, 17, 100, 411, 5000, len(data) - 1):
        p = tmp_path / f"cut{cut}.bsdf"
        p.write_bytes(data[:cut])
        with pytest.raises(FileFormatError, match="truncated|not a tensor_file|unrecognised"):
            RGLSource(p)


def test_bad_magic_and_version(tmp_path):
    data = bytearray(rgl_path("aurora_white").read_bytes())
    p = tmp_path / "magic.bsdf"
    p.write_bytes(b"tensor_filX\0" + bytes(data[12:]))
    with pytest.raises(FileFormatError, match="not a tensor_file"):
        RGLSource(p)
    # the .bsdf extension claims the file for the RGL reader: its own message, not "unrecognised"
    with pytest.raises(FileFormatError, match="not a tensor_file"):
        brdfactor.open_source(p)
    data[12] = 2
    p.write_bytes(bytes(data))
    with pytest.raises(FileFormatError, match="version 2.0"):
        RGLSource(p)


@pytest.mark.parametrize("edit,message", [
    (lambda f: f.pop("vndf"), "missing field.*vndf"),
    (lambda f: f.update(rgb=np.where(np.arange(f["rgb"].size).reshape(f["rgb"].shape) == 77,
                                     np.float32(np.nan), f["rgb"])), "'rgb' holds 1 NaN"),
    (lambda f: f.update(sigma=np.zeros_like(f["sigma"])), "sigma.*non-positive"),
    (lambda f: f.update(vndf=f["vndf"][:, :7]), "'vndf' has shape"),
    (lambda f: f.update(rgb=f["rgb"].astype(np.float64)), "'rgb' has dtype float64"),
    (lambda f: f.update(theta_i=f["theta_i"][::-1].copy()), "theta_i.*increasing"),
    (lambda f: f.update(vndf=np.zeros_like(f["vndf"])), "all zero"),
    (lambda f: f.update(spectra=f.pop("rgb")), "spectral"),
    (lambda f: f.update(jacobian=np.zeros(2, np.uint8)), "'jacobian' has shape"),
])
def test_field_validation(tmp_path, edit, message):
    f = _fields()
    edit(f)
    with pytest.raises(FileFormatError, match=message) as exc:
        RGLSource(_write(tmp_path, f))
    assert "bad_rgb.bsdf" in str(exc.value)


def test_container_validation(tmp_path):
    import struct

    data = bytearray(rgl_path("aurora_white").read_bytes())
    p = tmp_path / "c.bsdf"
    bad = bytearray(data)
    struct.pack_into("<I", bad, 14, 10 ** 6)
    p.write_bytes(bytes(bad))
    with pytest.raises(FileFormatError, match="field count"):
        RGLSource(p)
    # first field is 'version' (name_len 7 at byte 18); point its offset past the end
    off = 18 + 2 + 7 + 2 + 1
    bad = bytearray(data)
    struct.pack_into("<Q", bad, off, len(data) + 10)
    p.write_bytes(bytes(bad))
    with pytest.raises(FileFormatError, match="'version'.*runs past the end"):
        RGLSource(p)
    bad = bytearray(data)
    bad[off - 1] = 42  # dtype code
    p.write_bytes(bytes(bad))
    with pytest.raises(FileFormatError, match="unknown dtype code 42"):
        RGLSource(p)


def test_tensor_file_table_and_ranges(tmp_path):
    import struct

    from brdfactor.formats._tensor_file import encode_tensor_file, read_tensor_file

    fields = {"a": np.arange(6, dtype="<f4").reshape(2, 3), "empty": np.zeros((0, 4), "u1"),
              "c": np.array([1, -2, 3], "<i8")}
    data = encode_tensor_file(fields)
    back = read_tensor_file("x", data)
    assert list(back) == list(fields)
    for k, v in fields.items():
        assert back[k].dtype == v.dtype and back[k].shape == v.shape
        np.testing.assert_array_equal(back[k], v)
    # entry 0 is "a": name length at 18, name at 20, (ndim, dtype, offset) at 21
    bad = bytearray(data)
    bad[20:21] = b"c"  # "a" renamed to "c": the second "c" is a duplicate
    with pytest.raises(FileFormatError, match="'c' appears twice"):
        read_tensor_file("x", bytes(bad))
    bad = bytearray(data)
    bad[20] = 0xE9
    with pytest.raises(FileFormatError, match="entry 0 has a non-ASCII name"):
        read_tensor_file("x", bytes(bad))
    c_offset = back["c"].ctypes.data - np.frombuffer(data, "u1").ctypes.data
    bad = bytearray(data)
    struct.pack_into("<Q", bad, 24, c_offset)  # "a" moved onto "c"
    with pytest.raises(FileFormatError, match="'a' and 'c' overlap|'c' and 'a' overlap"):
        read_tensor_file("x", bytes(bad))
    bad = bytearray(data)
    struct.pack_into("<Q", bad, 24, 8)  # "a" inside the field table
    with pytest.raises(FileFormatError, match="'a' starts at byte 8, inside the field table"):
        read_tensor_file("x", bytes(bad))
    with pytest.raises(FileFormatError, match="entry 0 \\(name\\) runs past the end"):
        read_tensor_file("x", data[:20])


_HEAD = None


def _head_bytes():
    global _HEAD
    if _HEAD is None:
        _HEAD = rgl_path("aurora_white").read_bytes()
    return _HEAD


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.integers(0, 2600), st.integers(0, 255)), min_size=1, max_size=6),
       cut=st.one_of(st.none(), st.integers(0, 700_000)))
def test_fuzz_header_never_crashes(tmp_path, edits, cut):
    data = bytearray(_head_bytes())
    for pos, val in edits:
        data[pos] = val
    if cut is not None:
        data = data[:cut]
    p = tmp_path / "fuzz.bsdf"
    p.write_bytes(bytes(data))
    try:
        src = RGLSource(p)
    except FileFormatError:
        return
    wi, wo = sample_pairs(50, seed=0)
    f = src.eval(wi, wo)
    assert f.shape == (50, 3) and np.all(np.isfinite(f)) and np.all(f >= 0)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(blob=st.binary(min_size=0, max_size=400), magic=st.booleans())
def test_fuzz_random_bytes(tmp_path, blob, magic):
    p = tmp_path / "random.bsdf"
    p.write_bytes((b"tensor_file\0\x01\x00" if magic else b"") + blob)
    with pytest.raises(FileFormatError):
        RGLSource(p)


def test_rgl_is_fitted_and_validated_as_a_dense_table():
    """RGL's eval stands for the dense measurement: fits sample it at random pairs and the
    evaluation validates on fresh pairs, instead of using the 8192 peak-crowded sensor points."""
    from brdfactor.evaluation.evaluate import is_scattered
    from brdfactor.factor.fit import fit

    src = RGLSource(rgl_path("chm_mint"))
    assert len(src.samples()) < 50_000 and not is_scattered(src)
    model = fit(src, samples=None, validation=0, seed=0, progress=False)
    assert model.meta["origin"] == "random pairs"
    # measured sources that are their samples still fit on them
    assert brdfactor.open_source(f"{shared_path('curet', 'abrdf.dat')}#5").sample_fit
