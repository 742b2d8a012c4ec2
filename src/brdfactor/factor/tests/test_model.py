"""The factored model: the product it evaluates, reciprocity by layout, errors."""
import numpy as np
import pytest

from brdfactor.directions import sample_pairs
from brdfactor.errors import InputError, SpecError
from brdfactor.factor import FactoredBRDF, LAYOUTS, get_layout
from brdfactor.factor.texture import sample_texture
from brdfactor.testing import TOL


def smooth_texture(res, seed):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:res, 0:res] / (res - 1)
    a = rng.uniform(0.2, 1.0, 3)
    return 0.3 + 0.7 * (0.5 + 0.5 * np.sin(3 * x[..., None] * a + 2 * y[..., None] * a[::-1]))


def test_pqp_is_the_product_of_three_lookups():
    p, q = smooth_texture(16, 0), smooth_texture(16, 1)
    fac = FactoredBRDF([p, q], [2.0, 1.0, 0.5], "pqp", "parabolic")
    wi, wo = sample_pairs(500, seed=2)
    m = fac.maps[0]
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=1, keepdims=True)
    expect = np.array([2.0, 1.0, 0.5]) * sample_texture(p, m.forward(wi)) * \
        sample_texture(q, m.forward(h)) * sample_texture(p, m.forward(wo))
    np.testing.assert_allclose(fac.eval(wi, wo), expect, rtol=1e-12)


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_reciprocity_follows_the_layout(name):
    lay = get_layout(name)
    texs = [smooth_texture(8, k) for k in range(lay.n_textures)]
    fac = FactoredBRDF(texs, 1.0, lay, "concentric")
    wi, wo = sample_pairs(300, seed=5)
    same = np.allclose(fac.eval(wi, wo), fac.eval(wo, wi), rtol=TOL["reciprocity"])
    assert same == lay.reciprocal


def test_below_horizon_is_zero_and_quantisation():
    fac = FactoredBRDF([smooth_texture(8, 0), smooth_texture(8, 1)], 1.0)
    wi = np.array([[0.0, 0.6, -0.8], [0.0, 0.6, 0.8]])
    wo = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    f = fac.eval(wi, wo)
    assert (f[0] == 0).all() and (f[1] > 0).all()
    f8 = fac.eval(wi, wo, quantize=8)
    assert np.allclose(f8[1], f[1], rtol=0.02) and not np.array_equal(f8[1], f[1])


def test_bad_construction():
    with pytest.raises(InputError, match="needs 2 textures"):
        FactoredBRDF([np.ones((4, 4, 3))], 1.0, "pqp")
    with pytest.raises(SpecError, match="valid choices"):
        FactoredBRDF([np.ones((4, 4, 3))] * 2, 1.0, "pxq")
    with pytest.raises(InputError, match="non-finite"):
        FactoredBRDF([np.full((4, 4, 3), np.nan), np.ones((4, 4, 3))], 1.0)


def test_log8_lookups_are_geometric_interpolation_the_linear_system_models():
    """With log8 textures each lookup is exp(bilinear(log T)) (McCool et al.'s log-space
    system): factors that are exponentials of linear functions of (s, t) are then
    reproduced everywhere inside the texel centres, to the code step, across decades
    of dynamic range — where the linear lookup is off by far more."""
    res = 16
    j, i = np.mgrid[0:res, 0:res]
    s_c, t_c = (i + 0.5) / res, (j + 0.5) / res
    p = np.exp(-6.0 * (s_c + t_c))[..., None] * np.array([1.0, 0.9, 0.8])
    q = np.exp(-9.0 * s_c + 2.0 * t_c - 2.0)[..., None] * np.ones(3)
    fac = FactoredBRDF([p, q], [2.0, 1.0, 0.5], "pqp", "orthographic:shrink=1", interpolation="log")
    linear = FactoredBRDF([p, q], [2.0, 1.0, 0.5], "pqp", "orthographic:shrink=1")
    wi, wo = sample_pairs(4000, seed=8)
    m = fac.maps[0]
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=1, keepdims=True)
    st = [m.forward(w) for w in (wi, h, wo)]
    inside = np.all([(x > 0.5 / res) & (x < 1 - 0.5 / res) for x in np.hstack(st).T], axis=0)

    def exact(x, k):
        return np.exp(-6.0 * (x[:, 0] + x[:, 1])) if k == 0 else np.exp(-9.0 * x[:, 0] + 2.0 * x[:, 1] - 2.0)
    truth = (exact(st[0], 0) * exact(st[1], 1) * exact(st[2], 0))[:, None] * \
        np.array([2.0, 1.0, 0.5]) * np.array([1.0, 0.9, 0.8]) ** 2
    rel = np.abs(np.log(fac.eval(wi, wo, quantize="log8")[inside] / truth[inside]))
    spans = [span for _, _, span in fac.log8()]
    assert rel.max() <= (2 * spans[0] + spans[1]).max() / 510 + 1e-9
    exact = np.abs(np.log(fac.eval(wi, wo)[inside] / truth[inside]))  # float log model: exact
    assert exact.max() < 1e-10
    lin = np.abs(np.log(linear.eval(wi, wo)[inside] / truth[inside]))
    assert np.median(lin) > 5 * np.median(rel)
    assert fac.storage_8bit == "log8" and linear.storage_8bit == "unorm8"
    assert fac.storage_bytes(8) == linear.storage_bytes(8) + 2 * 24
    # a format stores one kind of model: no silent change of model
    for model, wrong in ((fac, "unorm8"), (linear, "log8")):
        with pytest.raises(InputError, match="cannot store"):
            model.eval(wi[:2], wo[:2], quantize=wrong)
    # float16 of a log model holds log T: the geometric model, to half precision
    f16 = fac.eval(wi, wo, quantize="float16")[inside]
    assert np.abs(np.log(f16 / truth[inside])).max() < 0.02


def test_unknown_quantisation_lists_the_choices():
    fac = FactoredBRDF([smooth_texture(8, 0), smooth_texture(8, 1)], 1.0)
    with pytest.raises(InputError, match="log8"):
        fac.eval(np.array([[0, 0, 1.0]]), np.array([[0, 0, 1.0]]), quantize="srgb")


def _planted_sum(kd=(0.05, 0.1, 0.02), interpolation="log"):
    rng = np.random.default_rng(7)
    maps = ["polar", "polar_sqrt", "polar", "parabolic", "concentric"]
    texs = [rng.uniform(0.2, 1.0, (1, 24, 3)) for _ in range(3)] + [smooth_texture(8, 1), smooth_texture(8, 2)]
    return FactoredBRDF(texs, [[2.0, 1.0, 0.5], [0.3, 0.6, 0.9]], "pqpd+hd", maps, kd=kd,
                        interpolation=interpolation)


@pytest.mark.parametrize("interpolation", ["log", "linear"])
def test_a_sum_with_kd_is_kd_plus_the_sum_of_its_terms(interpolation):
    """kd + Σ_k α_k ∏_{j∈k} T_j, against each term evaluated as a model of its own."""
    fac = _planted_sum(interpolation=interpolation)
    wi, wo = sample_pairs(800, seed=3)
    lay = fac.layout
    parts = [FactoredBRDF([fac.textures[t] for t in lay.term_textures(k)], fac.alphas[k], lay.term_layout(k),
                          [fac.maps[t] for t in lay.term_textures(k)], interpolation=interpolation)
             for k in range(lay.n_terms)]
    expect = fac.kd + sum(p.eval(wi, wo) for p in parts)
    np.testing.assert_allclose(fac.eval(wi, wo), expect, rtol=1e-12)
    assert np.all(fac.eval(wi, wo) >= fac.kd)


def test_polar_factors_make_the_model_isotropic_and_reciprocal():
    fac = _planted_sum()
    wi, wo = sample_pairs(500, seed=4)
    assert not fac.isotropic  # the hd term has 2-D maps
    polar = FactoredBRDF(fac.textures[:3], fac.alphas[0], "pqpd", fac.maps[:3], kd=fac.kd, interpolation="log")
    assert polar.isotropic and polar.reciprocal
    np.testing.assert_allclose(polar.eval(wi, wo), polar.eval(wo, wi), rtol=1e-12)
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    np.testing.assert_allclose(polar.eval(wi @ R.T, wo @ R.T), polar.eval(wi, wo), rtol=1e-9)


def test_storage_of_a_sum_counts_every_alpha_and_kd():
    fac = _planted_sum()
    texels = 3 * 24 + 2 * 64
    assert fac.storage_bytes(8) == texels * 3 + 2 * 12 + 12 + 24 * 5
    no_kd = _planted_sum(kd=None)
    assert not no_kd.has_kd and no_kd.storage_bytes(8) == fac.storage_bytes(8) - 12
    with pytest.raises(InputError, match="alphas"):
        fac.alpha
    with pytest.raises(InputError, match=r"shape \(2, 3\)"):
        FactoredBRDF(fac.textures, [1.0, 1.0, 1.0], "pqpd+hd", fac.maps)
    with pytest.raises(InputError, match="kd"):
        FactoredBRDF(fac.textures, fac.alphas, "pqpd+hd", fac.maps, kd=[-1, 0, 0])


def test_sum_layout_specs():
    lay = get_layout("pqp+pqp")
    assert lay.n_terms == 2 and lay.texture_names == ("p", "q", "p2", "q2") and lay.reciprocal
    assert lay.term_layout(1).factors == get_layout("pqp").factors
    with pytest.raises(SpecError, match="at most 3 terms"):
        get_layout("pp+pp+pp+pp")
    with pytest.raises(SpecError, match="valid choices|pqp"):
        get_layout("pqp+nope")


def test_float_and_8bit_evaluation_with_shared_lookups_is_the_two_evaluations():
    """``eval_float_and_8bit`` (one set of lookups for both) returns exactly ``eval`` and
    ``eval(quantize=storage_8bit)``, 0 below the horizon included."""
    import brdfactor
    from brdfactor.directions import sample_pairs

    fac = brdfactor.fit("ggx:alpha=0.3", layout="pqp", resolution=8, samples=3000, validation=0, progress=False)
    wi, wo = sample_pairs(2000, seed=2)
    wo[:50, 2] *= -1
    f, q = fac.eval_float_and_8bit(wi, wo)
    np.testing.assert_array_equal(f, fac.eval(wi, wo, check=False))
    np.testing.assert_array_equal(q, fac.eval(wi, wo, check=False, quantize=fac.storage_8bit))
    assert not f[:50].any() and f[50:].all()


@pytest.mark.parametrize("name", [*sorted(LAYOUTS), "pqp+hd", "pqpd+pqp+hd"])
@pytest.mark.parametrize("interpolation", ["log", "linear"])
def test_every_layout_evaluates_its_lookups_of_textures_of_different_sizes(name, interpolation):
    """The evaluation (all lookups of all textures gathered from one concatenated table)
    equals the product of each factor's own lookup of its own texture
    (:func:`~brdfactor.factor.texture.sample_texture`), texture by texture, with textures of
    different sizes: ``exp`` of the lookup of ``log T`` for a log model."""
    from brdfactor.directions.rusinkiewicz import difference_vector

    lay = get_layout(name)
    texs = [smooth_texture(6 + 3 * k, k)[:, : 5 + 2 * k] for k in range(lay.n_textures)]
    alphas = np.array([[1.5, 1.0, 0.7]] * lay.n_terms)
    fac = FactoredBRDF(texs, alphas, lay, "concentric", interpolation=interpolation)
    wi, wo = sample_pairs(700, seed=11)
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=1, keepdims=True)
    dirs = {"wi": wi, "wo": wo, "h": h, "d": difference_vector(wi, wo, h)}
    expect = np.zeros((len(wi), 3))
    for k in range(lay.n_terms):
        term = np.broadcast_to(alphas[k], (len(wi), 3)).copy()
        for (proj, t), kk in zip(lay.factors, lay.term_of_factor()):
            if kk != k:
                continue
            st = fac.maps[t].forward(dirs[proj])
            term *= np.exp(sample_texture(np.log(texs[t]), st)) if interpolation == "log" \
                else sample_texture(texs[t], st)
        expect += term
    np.testing.assert_allclose(fac.eval(wi, wo), expect, rtol=1e-12)
