"""Generic scattered samples (.npz / CSV) and the shared scattered-data interpolant."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfactor.directions import from_spherical, sample_pairs
from brdfactor.errors import FileFormatError, InputError
from brdfactor.formats import scattered
from brdfactor.formats._scattered_interp import ScatteredInterpolant
from brdfactor.registry import detect_format, open_source
from brdfactor.testing import TOL

FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _data(n=50, seed=0):
    wi, wo = sample_pairs(n, seed=seed)
    f = np.random.default_rng(seed).uniform(0.05, 2.0, (n, 3))
    return wi, wo, f


# -- npz ----------------------------------------------------------------------------------
def test_npz_round_trip(tmp_path):
    wi, wo, f = _data()
    w = np.linspace(0.5, 1.5, len(f))
    path = scattered.write_samples_npz(tmp_path / "s.npz", wi, wo, f, w, name="demo", isotropic=True)
    assert detect_format(path).name == "samples-npz"
    src = open_source(str(path))
    s = src.samples()
    np.testing.assert_array_equal(s.wi, wi)
    np.testing.assert_array_equal(s.f, f)
    np.testing.assert_array_equal(s.weight, w)
    assert src.name == "demo" and src.isotropic and src.reciprocal and src.measured


def test_npz_single_channel_and_invalid_values(tmp_path):
    wi, wo, f = _data(6)
    g = f[:, 0].copy()
    g[1], g[2], g[3] = np.nan, -0.1, 0.0
    src = open_source(str(scattered.write_samples_npz(tmp_path / "g.npz", wi, wo, g)))
    s = src.samples()
    assert s.f.shape == (6, 3)
    np.testing.assert_array_equal(s.f[:, 1], g)      # kept as measured (NaN included)
    assert list(s.valid[:, 0]) == [True, False, False, False, True, True]
    info = src.info()
    assert (info["nan"], info["negative"], info["zero"], info["invalid_total"]) == (3, 3, 3, 9)
    # invalid measurements never leak into the interpolation
    assert np.all(np.isfinite(src.eval(wi, wo))) and np.all(src.eval(wi, wo) >= 0)


def test_npz_with_pickled_object_array_is_refused(tmp_path):
    wi, wo, f = _data(4)
    path = tmp_path / "evil.npz"
    np.savez(path, wi=wi, wo=wo, f=np.array([{"a": 1}] * 4, dtype=object))
    with pytest.raises(FileFormatError, match="pickle"):
        open_source(str(path))


@pytest.mark.parametrize("change, problem", [
    (lambda d: d.update(wi=d["wi"][:, :2]), r"wi must have shape \(N, 3\)"),
    (lambda d: d["wo"].__setitem__((3, 0), np.nan), "wo row 3: NaN or inf"),
    (lambda d: d["wi"].__setitem__(7, d["wi"][7] * 1.01), "wi row 7: not a unit vector"),
    (lambda d: d["wo"].__setitem__(2, [0.6, 0.0, -0.8]), "wo row 2: at or below the horizon"),
    (lambda d: d.update(f=d["f"][:-1]), r"f must have shape \(50,\) or \(50, 3\)"),
    (lambda d: d.update(weight=-np.ones(50)), "weight row 0"),
    (lambda d: d.update(fr=d.pop("f")), r"unknown arrays \['fr'\]"),
    (lambda d: d.pop("wo"), r"missing arrays \['wo'\]"),
])
def test_npz_validation(tmp_path, change, problem):
    wi, wo, f = _data()
    d = {"wi": wi.copy(), "wo": wo.copy(), "f": f.copy(), "weight": np.ones(50)}
    change(d)
    path = tmp_path / "bad.npz"
    np.savez(path, **d)
    with pytest.raises(FileFormatError, match=problem):
        scattered.read_npz(path)


def test_empty_rows_below_the_horizon_are_dropped_and_counted(tmp_path):
    """A grid evaluated with ``brdfactor eval`` (``directions merl``) has rows below the
    horizon with value 0: no measurement, dropped and counted; a row below the horizon
    that carries a value is still an error."""
    wi, wo, f = _data()
    wo[[4, 9], 2] *= -1
    f[[4, 9]] = 0.0
    f[9, 1] = np.nan
    w = np.arange(50.0)
    np.savez(tmp_path / "grid.npz", wi=wi, wo=wo, f=f, weight=w)
    src = scattered.read_npz(tmp_path / "grid.npz")
    keep = np.setdiff1d(np.arange(50), [4, 9])
    s = src.samples()
    assert len(s) == 48 and s.meta["below_horizon_dropped"] == 2
    np.testing.assert_array_equal(s.wo, wo[keep])
    np.testing.assert_array_equal(s.weight, w[keep])
    f[4, 2] = 0.1  # a value below the horizon: an error naming the row
    np.savez(tmp_path / "bad.npz", wi=wi, wo=wo, f=f)
    with pytest.raises(FileFormatError, match="wo row 4: at or below the horizon"):
        scattered.read_npz(tmp_path / "bad.npz")


def test_writer_validates_and_is_atomic(tmp_path):
    wi, wo, f = _data(5)
    path = tmp_path / "w.npz"
    with pytest.raises(InputError, match="below the horizon"):
        scattered.write_samples_npz(path, wi * [1, 1, -1], wo, f)
    assert not path.exists() and list(tmp_path.iterdir()) == []


@FUZZ
@given(data=st.binary(max_size=400))
def test_fuzz_npz_bytes(tmp_path, data):
    path = tmp_path / "fuzz.npz"
    path.write_bytes(b"PK\x03\x04" + data)
    with pytest.raises(FileFormatError):
        scattered.read_npz(path)


# -- csv ----------------------------------------------------------------------------------
def _angles(n=20, seed=1):
    rng = np.random.default_rng(seed)
    return rng.uniform(0, 85, (n, 2)), rng.uniform(-180, 180, (n, 2)), rng.uniform(0.1, 1.0, (n, 3))


def _write_csv(path, header, rows, comments=()):
    path.write_text("\n".join(list(comments) + [header] + [",".join(f"{x:.17g}" for x in r) for r in rows]) + "\n")
    return path


def test_csv_degrees_and_radians_agree(tmp_path):
    th, ph, f = _angles()
    deg_rows = np.column_stack([th[:, 0], ph[:, 0], th[:, 1], ph[:, 1], f])
    a = _write_csv(tmp_path / "deg.csv", "theta_i[deg],phi_i[deg],theta_o[deg],phi_o[deg],r,g,b", deg_rows)
    b = _write_csv(tmp_path / "rad.csv", "theta_i,phi_i,theta_v,phi_v,r,g,b",
                   np.column_stack([np.radians(deg_rows[:, :4]), f]), comments=["# unit: rad"])
    c = _write_csv(tmp_path / "mix.csv", "Theta_i [deg], phi_i[rad], theta_o, phi_o, r, g, b",
                   np.column_stack([th[:, 0], np.radians(ph[:, 0]), th[:, 1], ph[:, 1], f]),
                   comments=["# name: mixed", "# unit: deg"])
    sa, sb, sc = (open_source(str(p)) for p in (a, b, c))
    wi = from_spherical(np.radians(th[:, 0]), np.radians(ph[:, 0]))
    wo = from_spherical(np.radians(th[:, 1]), np.radians(ph[:, 1]))
    for s in (sa, sb, sc):
        np.testing.assert_allclose(s.samples().wi, wi, atol=TOL["direction"])
        np.testing.assert_allclose(s.samples().wo, wo, atol=TOL["direction"])
        np.testing.assert_allclose(s.samples().f, f, rtol=1e-15)
    assert sc.name == "mixed" and detect_format(a).name == "samples-csv"


def test_csv_vectors_single_channel_weight_and_crlf(tmp_path):
    wi, wo, f = _data(10)
    rows = np.column_stack([wi, wo, f[:, 0], np.arange(10.0)])
    path = tmp_path / "v.csv"
    text = "wi_x,wi_y,wi_z,wo_x,wo_y,wo_z,f,weight\r\n" + "\r\n".join(
        ",".join(f"{x:.17g}" for x in r) for r in rows) + "\r\n"
    path.write_text(text, newline="")
    s = open_source(str(path)).samples()
    np.testing.assert_allclose(s.wi, wi, rtol=1e-15)
    np.testing.assert_array_equal(s.f, np.repeat(f[:, :1], 3, axis=1))
    np.testing.assert_array_equal(s.weight, np.arange(10.0))


@pytest.mark.parametrize("header, rows, problem", [
    ("theta_i[deg],phi_i[deg],theta_o[deg],f", [[10, 0, 20, 0.5]], "missing column.*phi_o"),
    ("theta_i,phi_i,theta_o,phi_o,f", [[10, 0, 20, 0, 0.5]], "no angle unit for theta_i"),
    ("theta_i[deg],phi_i[deg],theta_o[deg],phi_o[deg],r,g", [[10, 0, 20, 0, 0.5, 0.5]],
     "missing value column"),
    ("theta_i[deg],phi_i[deg],theta_o[deg],phi_o[deg],f", [[10, 0, 20, 0, 0.5], [95, 0, 20, 0, 0.5]],
     r"line 3: theta_i = 95 is not in \[0, 90\)"),
    ("theta_i[deg],phi_i[deg],theta_o[deg],phi_o[furlong],f", [[10, 0, 20, 0, 0.5]], "unknown unit"),
    ("wi_x,wi_y,wi_z,wo_x,wo_y,wo_z,f", [[0, 0, 1, 0, 0, 1, 1], [0, 0, 2, 0, 0, 1, 1]],
     "wi line 3: not a unit vector"),
])
def test_csv_errors(tmp_path, header, rows, problem):
    path = _write_csv(tmp_path / "bad.csv", header, rows)
    with pytest.raises(FileFormatError, match=problem):
        open_source(str(path))


def test_csv_bad_fields(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("# unit: deg\ntheta_i,phi_i,theta_o,phi_o,f\n10,0,20,0,0.5\n10,0,abc,0,1\n")
    with pytest.raises(FileFormatError, match="line 4: theta_o = 'abc' is not a number"):
        scattered.read_csv(path)
    path.write_text("# unit: deg\ntheta_i,phi_i,theta_o,phi_o,f\n10,0,20,0\n")
    with pytest.raises(FileFormatError, match="line 3: 4 fields, header has 5"):
        scattered.read_csv(path)
    path.write_text("# unit: deg\ntheta_i,phi_i,theta_o,phi_o,f\n10,nan,20,0,1\n")
    with pytest.raises(FileFormatError, match="line 3: phi_i is NaN"):
        scattered.read_csv(path)
    path.write_text("# unit: deg\ntheta_i,phi_i,theta_o,phi_o,f\n10,0,20,0,nan\n10,0,30,0,0.2\n")
    assert scattered.read_csv(path).info()["nan"] == 3


def test_csv_settings_anywhere_and_checked(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("# a plain comment\ntheta_i,phi_i,theta_o,phi_o,f\n# Unit: DEG\n10,0,20,0,0.5\n"
                    "# name: late name\n# reciprocal: no\n# ISOTROPIC: true\n20,0,30,0,0.4\n")
    src = scattered.read_csv(path)
    assert (src.name, src.reciprocal, src.isotropic, len(src.samples())) == ("late name", False, True, 2)
    np.testing.assert_allclose(src.samples().wi[0], from_spherical(np.radians(10.0), 0.0), atol=1e-15)
    for line, problem in (("# isotropic: maybe", "line 1: isotropic must be yes or no"),
                          ("# unit: grad", "line 1: unknown unit 'grad'")):
        path.write_text(f"{line}\ntheta_i[deg],phi_i[deg],theta_o[deg],phi_o[deg],f\n10,0,20,0,0.5\n")
        with pytest.raises(FileFormatError, match=problem):
            scattered.read_csv(path)
    path.write_text("# only comments\n\n")
    with pytest.raises(FileFormatError, match="no header line"):
        scattered.read_csv(path)
    path.write_text("theta_i[deg],phi_i[deg],theta_o[deg],phi_o[deg],f\n")
    with pytest.raises(FileFormatError, match="no data rows"):
        scattered.read_csv(path)


@FUZZ
@given(text=st.text(max_size=300))
def test_fuzz_csv_text(tmp_path, text):
    path = tmp_path / "fuzz.csv"
    path.write_text("# unit: deg\ntheta_i,phi_i,theta_o,phi_o,f\n" + text, encoding="utf-8")
    try:
        src = scattered.read_csv(path)
    except FileFormatError:
        return
    assert len(src.samples()) >= 1


# -- the interpolant ----------------------------------------------------------------------
@FUZZ
@given(seed=st.integers(0, 10_000), n=st.integers(1, 60), k=st.integers(1, 12), iso=st.booleans())
def test_interpolant_properties(seed, n, k, iso):
    wi, wo, f = _data(n, seed)
    valid = np.random.default_rng(seed + 1).random((n, 3)) > 0.2
    ip = ScatteredInterpolant(wi, wo, f, valid, reciprocal=True, isotropic=iso, k=k)
    qi, qo = sample_pairs(200, seed=seed + 2)
    g = ip(qi, qo)
    np.testing.assert_allclose(ip(qo, qi), g, rtol=TOL["scattered_interp"], atol=1e-300)
    for c in range(3):
        v = f[valid[:, c], c]
        if v.size:
            assert np.all((g[:, c] == 0) | ((g[:, c] >= v.min() * (1 - 1e-12)) & (g[:, c] <= v.max() * (1 + 1e-12))))
        else:
            assert np.all(g[:, c] == 0)
    at = ip(wi, wo)      # reproduces every valid measurement
    np.testing.assert_allclose(at[valid], f[valid], rtol=TOL["scattered_interp"])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_isotropic_flag_gives_an_isotropic_interpolant(tmp_path):
    wi, wo, f = _data(80, 5)
    qi, qo = sample_pairs(300, seed=6)
    r = _rot_z(1.1)
    iso = scattered.read_npz(scattered.write_samples_npz(tmp_path / "i.npz", wi, wo, f, isotropic=True))
    aniso = scattered.read_npz(scattered.write_samples_npz(tmp_path / "a.npz", wi, wo, f))
    g = iso.eval(qi, qo)
    np.testing.assert_allclose(iso.eval(qi @ r.T, qo @ r.T), g, rtol=1e-9)
    assert not np.allclose(aniso.eval(qi @ r.T, qo @ r.T), aniso.eval(qi, qo), rtol=1e-3)
    # a measurement rotated about the normal is the same measurement for an isotropic source
    np.testing.assert_allclose(iso.eval(wi @ r.T, wo @ r.T), f, rtol=1e-9)
    assert iso.info()["interpolation"]["isotropic"] is True
    # the CSV comment declares the same
    path = tmp_path / "iso.csv"
    path.write_text("# unit: deg\n# isotropic: yes\ntheta_i,phi_i,theta_o,phi_o,f\n10,0,20,0,1\n")
    assert scattered.read_csv(path).isotropic


def test_interpolant_k1_is_nearest_neighbour():
    wi, wo, f = _data(40, 3)
    ip = ScatteredInterpolant(wi, wo, f, np.ones_like(f, bool), reciprocal=False, k=1)
    qi, qo = sample_pairs(100, seed=4)
    d = np.linalg.norm(qi[:, None] - wi[None], axis=2) ** 2 + np.linalg.norm(qo[:, None] - wo[None], axis=2) ** 2
    np.testing.assert_allclose(ip(qi, qo), f[np.argmin(d, axis=1)], rtol=1e-15)
