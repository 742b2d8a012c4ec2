"""The separable model: its sum of lookups, parameterisations, storage, file, registry."""
import numpy as np
import pytest

from brdfactor.baselines import BASELINES, SeparableBRDF, equal_storage_resolution, get_baseline
from brdfactor.baselines.matrix import FILL_WEIGHT, fill_outside, sample_matrix, texel_grid
from brdfactor.baselines.params import PARAMS, get_param, gram_schmidt_frame
from brdfactor.baselines.separable import quantize_texture
from brdfactor.directions import half_vector, sample_pairs
from brdfactor.errors import FileFormatError, InputError, SpecError
from brdfactor.factor import FactoredBRDF
from brdfactor.factor.layout import project
from brdfactor.factor.maps import get_map
from brdfactor.factor.texture import sample_texture
from brdfactor.testing import TOL

from ._common import planted, planted_texture


def test_eval_is_the_sum_of_products_of_lookups():
    g = planted_texture("parabolic", 12, 3, terms=2)
    h = planted_texture("concentric", 10, 4, terms=2) - 0.8  # signed h
    m = SeparableBRDF(g, h, "halfdiff", ("parabolic", "concentric"))
    wi, wo = sample_pairs(400, seed=1)
    hv = half_vector(wi, wo)
    s, b = gram_schmidt_frame(hv)
    d = np.stack([(wi * s).sum(1), (wi * b).sum(1), (wi * hv).sum(1)], axis=1)
    pu, pv = get_map("parabolic"), get_map("concentric")
    expect = sum(sample_texture(g[k], pu.forward(hv)) * sample_texture(h[k], pv.forward(d)) for k in range(2))
    np.testing.assert_allclose(m.eval(wi, wo), expect, rtol=1e-12, atol=1e-14)
    assert m.signed and m.terms == 2 and m.n_textures == 4
    below = wi.copy()
    below[:, 2] *= -1
    assert not m.eval(below, wo).any()


def test_gram_schmidt_frame_is_orthonormal_right_handed():
    wi, wo = sample_pairs(1000, seed=2)
    h = half_vector(wi, wo)
    s, b = gram_schmidt_frame(h)
    for x, y in ((s, b), (s, h), (b, h)):
        np.testing.assert_allclose((x * y).sum(1), 0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(s, axis=1), 1, rtol=1e-12)
    np.testing.assert_allclose(np.cross(s, b), h, atol=1e-12)
    assert np.all(s[:, 0] >= 0)  # s = x - (x.h)h, normalised: s_x = (1 - h_x^2)/|.| >= 0
    s1, b1 = gram_schmidt_frame(np.array([[1.0, 0.0, 0.0]]))  # h along the tangent: uses y
    np.testing.assert_allclose(np.cross(s1, b1), [[1.0, 0.0, 0.0]], atol=1e-15)


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_param_inverse_undoes_forward(name):
    p = get_param(name)
    wi, wo = sample_pairs(2000, seed=3)
    u, v = p.forward(wi, wo)
    assert np.all(u[:, 2] >= 0) and np.all(v[:, 2] >= 0)
    wi2, wo2, ok = p.inverse(u, v)
    assert ok.all()
    np.testing.assert_allclose(wi2, wi, atol=TOL["direction"])
    np.testing.assert_allclose(wo2, wo, atol=TOL["direction"])


def test_rusinkiewicz_param_agrees_with_the_layout_projection():
    wi, wo = sample_pairs(500, seed=4)
    h, d = get_param("halfdiff-rus").forward(wi, wo)
    np.testing.assert_allclose(d, project("d", wi, wo), atol=1e-14)
    with pytest.raises(SpecError, match="valid choices: halfdiff, halfdiff-rus, viewhalf, wiwo"):
        get_param("hd")


def test_invalid_pairs_are_reported():
    # viewhalf: u = wo, v = h with wo . h < 0 is no pair; halfdiff: wo below the horizon
    wo = np.array([[0.6, 0.0, 0.8]])
    h = np.array([[-0.8, 0.0, 0.6]])
    assert not get_param("viewhalf").inverse(wo, h)[2][0]
    assert get_param("viewhalf").inverse(wo, np.array([[0.0, 0.0, 1.0]]))[2][0]
    hz = np.array([[0.0, 0.0, 1.0]])
    d_grazing = np.array([[0.0, 0.999, np.sqrt(1 - 0.999 ** 2)]])
    assert get_param("halfdiff").inverse(hz, d_grazing)[2][0]
    h_tilted = np.array([[0.0, np.sin(1.2), np.cos(1.2)]])
    assert not get_param("halfdiff").inverse(h_tilted, d_grazing)[2][0]


def test_matrix_marks_invalid_pairs_and_values():
    src = planted("halfdiff", 8)
    mat = sample_matrix(src, "halfdiff", "parabolic", 8, invalid_pairs="mask")
    inv = mat.counts["invalid_pairs"]
    assert 0 < inv < mat.counts["pairs"]
    assert np.count_nonzero(mat.W[0] == 0) == inv
    np.testing.assert_array_equal(mat.F[:, mat.W[0] == 0], 0)
    # "fill": valid entries unchanged, the others a low-weight continuation of their row
    filled = sample_matrix(src, "halfdiff", "parabolic", 8, invalid_pairs="fill")
    ok = mat.W > 0
    np.testing.assert_array_equal(filled.F[ok], mat.F[ok])
    np.testing.assert_array_equal(filled.W[ok], mat.W[ok])
    rows = ok.any(axis=2)
    hole = ~ok & rows[:, :, None]
    assert filled.counts["filled"] == np.count_nonzero(hole)  # over the 3 channels
    np.testing.assert_allclose(filled.W[hole], FILL_WEIGHT)
    lo = np.where(ok, mat.F, np.inf).min(axis=2, keepdims=True)
    hi = np.where(ok, mat.F, -np.inf).max(axis=2, keepdims=True)
    inside = (filled.F >= lo - 1e-12) & (filled.F <= hi + 1e-12)  # means of a row's values
    assert np.all(inside | ~rows[:, :, None])

    class NaNSource(type(src)):
        measured = True

        def _eval(self, wi, wo):
            f = super()._eval(wi, wo)
            f[::7, 1] = np.nan
            f[::11, 2] = 0.0
            return f
    bad = NaNSource(src.g, src.h, "wiwo", "parabolic")
    m2 = sample_matrix(bad, "wiwo", "parabolic", 8, invalid_pairs="mask")
    assert m2.counts["nonfinite"] > 0 and m2.counts["nonpositive_measured"] > 0
    assert np.count_nonzero(m2.W[1] == 0) == m2.counts["nonfinite"]
    assert np.all(np.isfinite(m2.F))


def test_fill_outside_keeps_known_texels_and_is_linear():
    grid = texel_grid("parabolic", 16)
    rng = np.random.default_rng(0)
    tex = rng.uniform(1, 2, (2, 16, 16, 3))
    known = grid.inside
    a = fill_outside(tex, known)
    np.testing.assert_array_equal(a[:, known], tex[:, known])
    assert np.all(np.isfinite(a)) and a.min() >= 1 and a.max() <= 2  # means of neighbours
    np.testing.assert_allclose(fill_outside(3 * tex, known), 3 * a, rtol=1e-14)


def test_equal_storage_resolution():
    assert equal_storage_resolution(2048, 2) == 32
    assert equal_storage_resolution(2048, 8) == 16
    assert equal_storage_resolution(2048, 4) == 22
    for budget in (100, 2048, 5000):
        for n in (1, 2, 3, 6, 8):
            r = equal_storage_resolution(budget, n)
            assert n * r * r <= budget < n * (r + 1) ** 2
    with pytest.raises(InputError):
        equal_storage_resolution(3, 4)


def test_storage_counts_match_a_pqp_model_at_equal_budget():
    one = planted("wiwo", 32)
    pqp = FactoredBRDF([np.ones((32, 32, 3))] * 2, 1.0, "pqp")
    assert one.texel_count == pqp.texel_count == 2048
    four = SeparableBRDF(np.ones((4, 16, 16, 3)), np.ones((4, 16, 16, 3)))
    assert four.texel_count == 2048
    assert one.storage_bytes(8) == 2048 * 3 + 24 and four.storage_bytes(8) == 2048 * 3 + 96
    info = four.info()
    assert info["texels"] == 2048 and info["terms"] == 4 and info["resolutions"] == [[16, 16], [16, 16]]


def test_quantized_eval():
    m = planted("wiwo", 16)
    wi, wo = sample_pairs(500, seed=5)
    f = m.eval(wi, wo)
    for bits, tol in ((8, 2 / 255), (16, 2e-3)):
        fq = m.eval(wi, wo, quantize=bits)
        assert not np.array_equal(fq, f)
        assert np.max(np.abs(fq - f) / f) < 2 * tol
    signed = np.linspace(-1, 0.5, 48).reshape(4, 4, 3)
    q = quantize_texture(signed, 8)
    steps = q / np.abs(signed).max(axis=(0, 1)) * 127
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    with pytest.raises(InputError):
        m.eval(wi, wo, quantize=4)
    # srgb8 (the evaluation's storage of separable models): small texels survive, signed
    # textures fall back to snorm8
    tiny = np.geomspace(1e-4, 1.0, 48).reshape(4, 4, 3)
    assert np.all(quantize_texture(tiny, "srgb8")[tiny > 1e-3] > 0)
    assert np.count_nonzero(quantize_texture(tiny, 8) == 0) > np.count_nonzero(quantize_texture(tiny, "srgb8") == 0)
    np.testing.assert_array_equal(quantize_texture(signed, "srgb8"), q)
    assert m.storage_8bit == "srgb8" and np.all(m.eval(wi, wo, quantize="srgb8") > 0)


def test_save_load_roundtrip_exact(tmp_path):
    g = planted_texture("concentric", 8, 0, terms=2)
    h = planted_texture("parabolic", 6, 1, terms=2) - 1.0
    m = SeparableBRDF(g, h, "viewhalf", ("concentric", "parabolic:shrink=0.9"),
                      meta={"residual": [0.1, np.float64(0.2)], "iterations": np.int64(3)}, name="x")
    p = m.save(tmp_path / "m.npz")
    back = SeparableBRDF.load(p)
    np.testing.assert_array_equal(back.g, m.g)
    np.testing.assert_array_equal(back.h, m.h)
    assert back.param.name == "viewhalf" and back.maps == m.maps and back.name == "x"
    assert back.meta == {"residual": [0.1, 0.2], "iterations": 3}
    wi, wo = sample_pairs(300, seed=6)
    np.testing.assert_array_equal(back.eval(wi, wo), m.eval(wi, wo))
    with np.load(p, allow_pickle=False) as z:  # plain arrays, no pickles
        assert set(z.files) >= {"g", "h", "param", "maps", "meta"}
    assert not list(tmp_path.glob(".*tmp"))


def test_load_rejects_bad_files(tmp_path):
    p = tmp_path / "bad.npz"
    np.savez(p, g=np.ones((1, 4, 4, 3)))
    with pytest.raises(FileFormatError, match="bad.npz.*missing"):
        SeparableBRDF.load(p)
    good = planted("wiwo", 4).save(tmp_path / "good.npz")
    z = dict(np.load(good))
    z["param"] = np.array("nope")
    np.savez(p, **z)
    with pytest.raises(FileFormatError, match="bad.npz.*parameterisation"):
        SeparableBRDF.load(p)
    z["param"] = np.array("wiwo")
    z["h"] = np.ones((2, 4, 4, 3))
    np.savez(p, **z)
    with pytest.raises(FileFormatError, match="bad.npz.*terms"):
        SeparableBRDF.load(p)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(FileFormatError, match="junk.npz"):
        SeparableBRDF.load(tmp_path / "junk.npz")


def test_registry_lists_choices_and_fits_at_a_budget():
    with pytest.raises(SpecError) as e:
        get_baseline("pca")
    for name in BASELINES:
        assert name in str(e.value)
    src = planted("wiwo", 8)
    m = get_baseline("kautz1999-svd").fit(src, terms=4, texel_budget=512)
    assert m.g.shape == (4, 8, 8, 3) and m.texel_count <= 512
    assert m.meta["baseline"] == "kautz1999-svd" and m.meta["texel_budget"] == 512
    with pytest.raises(InputError, match="at most 1"):
        get_baseline("kautz1999-normalized").fit(src, terms=2)
    with pytest.raises(InputError, match="not both"):
        get_baseline("lawrence2004-nmf").fit(src, resolution=8, texel_budget=512)
