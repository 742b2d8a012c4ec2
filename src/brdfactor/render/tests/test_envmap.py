"""Environment maps (issue 11): reading and writing linear HDR images, the direction
convention, rotation, quadrature (the white furnace), the built-ins and the spec."""
from __future__ import annotations

import sys

import numpy as np
import pytest

from brdfactor.errors import FileFormatError, InputError, MissingDependencyError, SpecError
from brdfactor.render.envmaps import (ENVIRONMENTS, RGBE_PRECISION, EnvMap, direction_to_uv, get_envmap,
                                      read_envmap, read_linear_image, rotation_y, uv_to_direction,
                                      write_linear_image)
from brdfactor.render.envmaps.builtin import SUN_DIRECTION
from brdfactor.render.envmaps.hdrio import rgbe_encode
from brdfactor.testing import TOL, shared_path

#: the shared maps: (file, per-channel mean of the pixels, brightest pixel (row, column) and value),
#: recorded with OpenCV 5.1's Radiance reader (Greg Ward's rgbe.c), independent of ours
SHARED = [
    ("pedestrian_overpass_1k.hdr", (0.5048021525144577, 0.581226198002696, 0.6811329666525126),
     (248, 657), (33.5, 20.75, 0.0)),
    ("royal_esplanade_1k.hdr", (2.77682281935995, 2.2266362777518225, 1.3018149554063712),
     (18, 92), (49664.0, 40704.0, 17920.0)),
    ("venice_sunset_1k.hdr", (0.5246004140935838, 0.5614177838433534, 0.6622349923709407),
     (246, 614), (90.0, 34.5, 0.0)),
]


def _image(h=6, w=10, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.lognormal(0.0, 3.0, (h, w, 3)).astype(np.float32)
    a[0, 0] = 0.0
    a[1, 2] = (0.0, 5.0, 0.0)
    return a


def _rle_channel(values: np.ndarray) -> bytes:
    """New-style RLE of one channel of a scanline (runs of >= 3 as runs, else literals)."""
    out, j, n = bytearray(), 0, len(values)
    while j < n:
        k = j
        while k < n and k - j < 127 and values[k] == values[j]:
            k += 1
        if k - j >= 3:
            out += bytes([128 + k - j, values[j]])
            j = k
            continue
        k = j + 1
        while k < n and k - j < 128 and not (k + 2 < n and values[k] == values[k + 1] == values[k + 2]):
            k += 1
        out += bytes([k - j]) + bytes(values[j:k])
        j = k
    return bytes(out)


def _rgbe_file(path, image, *, rle=True, resolution=None, extra=b""):
    rgbe = rgbe_encode(image)
    h, w = rgbe.shape[:2]
    body = bytearray()
    for row in rgbe:
        if rle:
            body += bytes([2, 2, w >> 8, w & 255])
            for c in range(4):
                body += _rle_channel(row[:, c])
        else:
            body += row.tobytes()
    res = resolution or f"-Y {h} +X {w}".encode()
    path.write_bytes(b"#?RADIANCE\n" + extra + b"FORMAT=32-bit_rle_rgbe\n\n" + res + b"\n" + bytes(body))
    return path


# -- round trips -----------------------------------------------------------------------
def test_pfm_round_trip_is_bit_exact(tmp_path):
    a = _image(5, 7)
    write_linear_image(tmp_path / "a.pfm", a)
    b = read_linear_image(tmp_path / "a.pfm")
    assert b.dtype == np.float32 and b.shape == a.shape
    assert np.array_equal(b, a)
    # a grey map reads as three equal channels; big-endian (positive scale) too
    grey = np.arange(6, dtype=">f4").reshape(2, 3)
    (tmp_path / "g.pfm").write_bytes(b"Pf\n3 2\n1.0\n" + grey[::-1].tobytes())
    assert np.array_equal(read_linear_image(tmp_path / "g.pfm"), np.repeat(grey[..., None], 3, 2))


def test_exr_round_trip_is_bit_exact_and_half_and_luminance_files_read(tmp_path):
    exr = pytest.importorskip("OpenEXR")
    a = _image(6, 12)
    write_linear_image(tmp_path / "a.exr", a)
    assert np.array_equal(read_linear_image(tmp_path / "a.exr"), a)
    half = a.astype(np.float16)
    r, g, b = (np.ascontiguousarray(half[..., c]) for c in range(3))  # the bindings ignore strides
    header = {"compression": exr.PIZ_COMPRESSION, "type": exr.scanlineimage}
    with exr.File(header, {"R": r, "G": g, "B": b}) as f:
        f.write(str(tmp_path / "h.exr"))
    assert np.array_equal(read_linear_image(tmp_path / "h.exr"), half.astype(np.float32))
    with exr.File(header, {"Y": g}) as f:
        f.write(str(tmp_path / "y.exr"))
    assert np.array_equal(read_linear_image(tmp_path / "y.exr"), np.repeat(half[..., 1:2], 3, 2).astype(np.float32))


def test_hdr_round_trip_within_rgbe_precision(tmp_path):
    a = _image(8, 16)
    write_linear_image(tmp_path / "a.hdr", a)
    b = read_linear_image(tmp_path / "a.hdr")
    assert b.shape == a.shape
    err = np.abs(b - a) / np.maximum(a.max(axis=-1, keepdims=True), 1e-30)
    assert err.max() <= RGBE_PRECISION
    assert (b[0, 0] == 0).all() and b[1, 2, 0] == 0 and b[1, 2, 2] == 0
    # RLE-encoded, flat and the file we wrote decode to the same pixels
    assert np.array_equal(read_linear_image(_rgbe_file(tmp_path / "rle.hdr", a)), b)
    assert np.array_equal(read_linear_image(_rgbe_file(tmp_path / "flat.hdr", a, rle=False)), b)


def test_rgbe_values_and_orientations(tmp_path):
    # mantissa * 2^(E - 136), as SOURCES.md and rgbe.c: (128, 64, 0, 129) is (1, 0.5, 0)
    px = np.tile(np.array([128, 64, 0, 129], np.uint8), (2, 8, 1))
    px[1] = (255, 0, 0, 130)
    (tmp_path / "v.hdr").write_bytes(b"#?RGBE\n\n-Y 2 +X 8\n" + px.tobytes())
    v = read_linear_image(tmp_path / "v.hdr")
    assert v[0, 0].tolist() == [1.0, 0.5, 0.0] and v[1, 3].tolist() == [255 / 64, 0.0, 0.0]
    a = _image(4, 10)
    ref = read_linear_image(_rgbe_file(tmp_path / "ref.hdr", a))
    flipped = _rgbe_file(tmp_path / "up.hdr", a[::-1], resolution=b"+Y 4 +X 10")
    assert np.array_equal(read_linear_image(flipped), ref)
    mirrored = _rgbe_file(tmp_path / "mx.hdr", a[:, ::-1], resolution=b"-Y 4 -X 10")
    assert np.array_equal(read_linear_image(mirrored), ref)
    columns = _rgbe_file(tmp_path / "t.hdr", np.ascontiguousarray(a.transpose(1, 0, 2)), resolution=b"+X 10 -Y 4",
                         rle=False)  # scanlines of 4 < 8 pixels are flat
    assert np.array_equal(read_linear_image(columns), ref)
    columns_up = _rgbe_file(tmp_path / "t2.hdr", np.ascontiguousarray(a[::-1, ::-1].transpose(1, 0, 2)),
                            resolution=b"-X 10 +Y 4", rle=False)
    assert np.array_equal(read_linear_image(columns_up), ref)
    exposed = _rgbe_file(tmp_path / "e.hdr", a, extra=b"EXPOSURE=2\n")
    assert np.array_equal(read_linear_image(exposed), ref / 2)


def test_envmap_save_bakes_rotation(tmp_path):
    env = get_envmap("sky", height=16).rotated(90)
    env.save(tmp_path / "sky.pfm")
    back = read_envmap(tmp_path / "sky.pfm")
    assert back.rotation == 0 and np.array_equal(back.pixels, env.baked().pixels)


# -- the shared maps -------------------------------------------------------------------
@pytest.mark.parametrize("name,mean,brightest,value", SHARED, ids=[s[0] for s in SHARED])
def test_shared_maps_load_with_the_documented_size(name, mean, brightest, value):
    env = get_envmap(shared_path("envmaps", name))
    assert env.shape == (512, 1024, 3) and env.pixels.dtype == np.float32 and env.name == name
    assert np.isfinite(env.pixels).all() and (env.pixels >= 0).all()
    assert (env.pixels.max(axis=-1) > 0).mean() > 0.99
    np.testing.assert_allclose(env.pixels.astype(np.float64).mean(axis=(0, 1)), mean, rtol=TOL["envmap_reference"])
    assert env.pixels[brightest].tolist() == list(value)
    # top row is the zenith: the sky (upper half) is brighter than the ground
    lum = env.luminance()
    assert lum[:256].mean() > lum[256:].mean()
    assert (env.mean_radiance() > 0).all()


# -- the convention --------------------------------------------------------------------
def test_direction_convention_is_as_documented():
    d = np.array([[0, 0, -1], [1, 0, 0], [0, 0, 1], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], float)
    uv = direction_to_uv(d)
    np.testing.assert_allclose(uv[:4], [[0, 0.5], [0.25, 0.5], [0.5, 0.5], [0.75, 0.5]], atol=TOL["direction"])
    assert uv[4, 1] == 0 and uv[5, 1] == 1
    rng = np.random.default_rng(1)
    w = rng.normal(size=(1000, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    uv = direction_to_uv(w)
    assert ((uv >= 0) & (uv <= 1)).all() and (uv[:, 0] < 1).all()
    np.testing.assert_allclose(uv_to_direction(uv[:, 0], uv[:, 1]), w, atol=TOL["direction"])
    # a texel's value is the radiance at its centre, which directions() returns
    env = get_envmap("studio", height=32)
    np.testing.assert_allclose(env.radiance(env.directions()), env.pixels, rtol=1e-6, atol=1e-7)
    # a column: the left edge of the map is -z, its quarter is +x
    px = np.zeros((4, 8, 3), np.float32)
    px[:, 2] = 1.0  # column 2 of 8: centre u = 5/16, just right of +x
    env = EnvMap(px)
    assert env.radiance([[np.sin(2 * np.pi * 5 / 16), 0.0, -np.cos(2 * np.pi * 5 / 16)]])[0, 0] == pytest.approx(1.0)
    assert env.radiance([[0.0, 0.0, -1.0]])[0, 0] == 0.0


def test_rotating_by_phi_equals_looking_up_directions_rotated_by_minus_phi():
    env = get_envmap("sky", height=64).rotated(17.0)
    rng = np.random.default_rng(2)
    w = rng.normal(size=(2000, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    for phi in (0.0, 33.3, 90.0, -140.0, 725.0):
        got = env.rotated(phi).radiance(w)
        want = env.radiance(w @ rotation_y(-phi).T)
        np.testing.assert_allclose(got, want, rtol=TOL["envmap_rotation"], atol=TOL["envmap_rotation"])
    # physically: turning by +90 degrees about +y carries what was toward +x to -z
    base = get_envmap("studio", height=64)
    np.testing.assert_allclose(base.rotated(90).radiance([[0, 0.3, -1.0]]), base.radiance([[1.0, 0.3, 0]]),
                               rtol=TOL["envmap_rotation"])


def test_baked_rotation_is_a_column_shift():
    env = get_envmap("studio", height=32)
    k = 5
    baked = env.rotated(k * 360 / env.width).baked()
    assert baked.rotation == 0
    assert np.array_equal(baked.pixels, np.roll(env.pixels, -k, axis=1))
    rot = env.rotated(10.0)  # not a whole texel: interpolated along rows, as the lookup does
    np.testing.assert_allclose(rot.baked().pixels, rot.radiance(env.directions()), rtol=1e-5, atol=1e-6)
    assert rot.rotated(-10.0).rotation == 0.0


# -- quadrature ------------------------------------------------------------------------
def test_white_furnace_cosine_integral_over_the_upper_hemisphere_is_pi():
    env = get_envmap("white")
    assert env.shape == (256, 512, 3)
    omega = env.solid_angles()
    assert omega.sum() == pytest.approx(4 * np.pi, rel=1e-12)
    # the quadrature written out: sum over the texels of L cos(theta) dOmega, upper hemisphere
    d = env.directions()
    upper = d[..., 1] > 0
    e = np.einsum("hw,hwc->c", np.where(upper, d[..., 1], 0.0) * omega, env.pixels.astype(np.float64))
    np.testing.assert_allclose(e, np.pi, rtol=TOL["envmap_furnace"])
    # and through irradiance(), for tilted normals too (the clipping cuts through texels)
    normals = np.array([[0, 1, 0], [1, 0, 0], [0.3, 0.5, -0.8], [0, -1, 0], [0.1, -0.2, 0.97]])
    np.testing.assert_allclose(env.irradiance(normals), np.pi, rtol=TOL["envmap_furnace"])
    np.testing.assert_allclose(env.mean_radiance(), 1.0, rtol=1e-12)
    # an intensity scale scales it; a rotation does not change it
    np.testing.assert_allclose(env.scaled(2.5).rotated(40).irradiance([[0, 1, 0]]), 2.5 * np.pi,
                               rtol=TOL["envmap_furnace"])


def test_downsampling_keeps_the_mean_radiance():
    env = get_envmap("sky", height=64)
    small = env.downsampled(4)
    assert small.shape == (16, 32, 3)
    np.testing.assert_allclose(small.mean_radiance(), env.mean_radiance(), rtol=1e-6)
    with pytest.raises(InputError, match="cannot downsample"):
        env.downsampled(3)


def test_builtins_are_registered_and_plausible():
    assert ENVIRONMENTS.choices == ("white", "sky", "studio")
    assert len(ENVIRONMENTS.help().splitlines()) == 3 and all(ENVIRONMENTS.describe(n) for n in ENVIRONMENTS)
    with pytest.raises(SpecError, match="white, sky, studio|sky, studio, white"):
        ENVIRONMENTS["no-such-entry"]
    for name in ENVIRONMENTS:
        env = get_envmap(name)
        assert env.name == name and np.isfinite(env.pixels).all() and (env.pixels >= 0).all()
        assert env.height == ENVIRONMENTS[name].default_height
    sky = get_envmap("sky")
    assert sky.radiance([SUN_DIRECTION])[0].min() > 100 * sky.radiance([[0, 1.0, 0]])[0].max()
    assert sky.radiance([[0, 1.0, 0]])[0, 2] > sky.radiance([[0, 1.0, 0]])[0, 0]  # a blue zenith
    studio = get_envmap("studio")
    assert studio.pixels.max() > 100 * np.median(studio.pixels)  # soft boxes on a dark room


# -- specs -----------------------------------------------------------------------------
def test_spec_options_and_keywords():
    base = get_envmap("sky", height=32)
    env = get_envmap("sky?rotate=30,intensity=2,height=32")
    assert env.rotation == 30 and np.array_equal(env.pixels, base.pixels * np.float32(2))
    assert get_envmap("sky", rotate=30, intensity=2, height=32).rotation == 30
    assert get_envmap(base, rotate=10).rotation == 10
    for bad, match in [("sky?rotate=1,rotate=2", "given twice"), ("sky?spin=3", "rotate"),
                       ("sky?rotate=abc", "must be a number"), ("sky?intensity=-1", ">= 0"),
                       ("sky?height=1", "height"), ("sky?height=2.5", "integer"), ("", "white")]:
        with pytest.raises(SpecError, match=match):
            get_envmap(bad)
    with pytest.raises(SpecError, match="both|argument"):
        get_envmap("sky?rotate=3", rotate=4)


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(SpecError) as info:
        get_envmap("sunset")
    msg = str(info.value)
    assert "sunset" in msg and all(n in msg for n in ("white", "sky", "studio", ".hdr"))


def test_files_resolve_by_path_with_options(tmp_path):
    path = tmp_path / "env.pfm"
    write_linear_image(path, np.ones((4, 8, 3), np.float32))
    env = get_envmap(f"{path}?intensity=3")
    assert env.name == "env.pfm" and (env.pixels == 3).all()
    with pytest.raises(SpecError, match="built-in"):
        get_envmap(f"{path}?height=8")


# -- bad files -------------------------------------------------------------------------
def test_bad_and_truncated_files_name_the_file(tmp_path):
    a = _image(8, 16)
    good = _rgbe_file(tmp_path / "good.hdr", a)
    data = good.read_bytes()
    cases = {
        "trunc_half.hdr": (data[:len(data) // 2], "truncated"),
        "trunc_last.hdr": (data[:-1], "truncated"),
        "trunc_header.hdr": (data[:20], "header"),
        "extra.hdr": (data + b"\0\0", "unexpected bytes"),
        "badres.hdr": (data.replace(b"-Y 8 +X 16", b"-Y 8 +Y 16"), "resolution"),
        "huge.hdr": (data.replace(b"-Y 8 +X 16", b"-Y 99999 +X 99999"), "out of range"),
        "xyze.hdr": (data.replace(b"32-bit_rle_rgbe", b"32-bit_rle_xyze"), "FORMAT"),
        "garbage.hdr": (b"\x89PNG\r\n\x1a\n" + bytes(100), "not a Radiance .hdr"),
        "empty.exr": (b"", "not a Radiance .hdr"),
        "trunc.pfm": (b"PF\n4 2\n-1.0\n" + bytes(20), "truncated"),
        "nan.pfm": (b"PF\n1 1\n-1.0\n" + np.array([np.nan, 0, 0], "<f4").tobytes(), "NaN"),
        "neg.pfm": (b"PF\n1 1\n-1.0\n" + np.array([-1, 0, 0], "<f4").tobytes(), "negative"),
        "badhead.pfm": (b"PF\nfour 2\n-1.0\n" + bytes(96), "PFM header"),
    }
    bad_rle = bytearray(data)
    bad_rle[data.index(b"\x02\x02\x00\x10") + 4] = 0  # a zero-length run
    cases["zero_run.hdr"] = (bytes(bad_rle), "corrupt run-length")
    for name, (content, problem) in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(FileFormatError, match=problem) as info:
            read_linear_image(tmp_path / name)
        assert str(tmp_path / name) in str(info.value), name
    with pytest.raises(FileFormatError, match="no such file"):
        get_envmap(tmp_path / "missing.hdr")
    with pytest.raises(FileFormatError, match="folder"):
        read_linear_image(tmp_path)
    write_linear_image(tmp_path / "square.pfm", a[:, :8])
    with pytest.raises(FileFormatError, match="not an equirectangular") as info:
        get_envmap(tmp_path / "square.pfm")
    assert "square.pfm" in str(info.value)


def test_damaged_exr_names_the_file(tmp_path):
    pytest.importorskip("OpenEXR")
    write_linear_image(tmp_path / "a.exr", _image(16, 32))
    data = (tmp_path / "a.exr").read_bytes()
    for name, content in [("trunc.exr", data[:len(data) - 40]), ("head.exr", data[:30]),
                          ("magic.exr", data[:4] + bytes(200))]:
        (tmp_path / name).write_bytes(content)
        with pytest.raises(FileFormatError, match="OpenEXR") as info:
            read_linear_image(tmp_path / name)
        assert str(tmp_path / name) in str(info.value)


def test_writer_refuses_what_readers_refuse_and_writes_nothing(tmp_path):
    for bad, match in [(np.full((2, 2, 3), np.nan), "finite"), (-np.ones((2, 2, 3)), ">= 0"),
                       (np.ones((2, 2, 4)), "shape")]:
        with pytest.raises(InputError, match=match):
            write_linear_image(tmp_path / "x.pfm", bad)
    with pytest.raises(InputError, match="suffix"):
        write_linear_image(tmp_path / "x.png", np.ones((2, 2, 3)))
    assert list(tmp_path.iterdir()) == []


def test_missing_openexr_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "OpenEXR", None)  # import OpenEXR now raises ImportError
    with pytest.raises(MissingDependencyError, match=r"brdfactor\[render\].*openexr"):
        write_linear_image(tmp_path / "x.exr", np.ones((2, 2, 3)))
    assert list(tmp_path.iterdir()) == []


def test_old_style_runs_decode(tmp_path):
    p0, p1 = [128, 64, 0, 129], [255, 0, 0, 130]
    body = bytes(p0 + p1 + [1, 1, 1, 6]) + bytes(p1 * 8)
    (tmp_path / "old.hdr").write_bytes(b"#?RADIANCE\n\n-Y 2 +X 8\n" + body)
    v = read_linear_image(tmp_path / "old.hdr")
    assert v[0, 0].tolist() == [1.0, 0.5, 0.0] and (v[0, 1:] == v[1, 0]).all() and (v[1] == v[1, 0]).all()
    (tmp_path / "over.hdr").write_bytes(b"#?RADIANCE\n\n-Y 1 +X 8\n" + bytes(p0 + [1, 1, 1, 9]))
    with pytest.raises(FileFormatError, match="old-style run"):
        read_linear_image(tmp_path / "over.hdr")


def test_every_truncation_and_random_damage_is_a_file_format_error(tmp_path):
    rng = np.random.default_rng(3)
    for k, rle in enumerate((True, False)):
        data = _rgbe_file(tmp_path / f"g{k}.hdr", _image(6, 12, seed=k), rle=rle).read_bytes()
        path = tmp_path / "x.hdr"
        for cut in range(0, len(data), 3):
            path.write_bytes(data[:cut])
            with pytest.raises(FileFormatError):
                read_linear_image(path)
        for _ in range(200):  # damaged bytes: an error naming the file, or a valid image
            damaged = bytearray(data)
            for i in rng.integers(40, len(data), size=3):
                damaged[i] = rng.integers(0, 256)
            path.write_bytes(bytes(damaged))
            try:
                image = read_linear_image(path)
            except FileFormatError as exc:
                assert str(path) in str(exc)
            else:
                assert image.shape == (6, 12, 3) and np.isfinite(image).all()
