"""Texture lookups behave as a GPU's: texel centres, bilinear, clamp-to-edge."""
import numpy as np
from hypothesis import given, settings, strategies as st

from brdfactor.factor.texture import LOG8_MAX_SPAN, bilinear_weights, encode_log8, quantize_srgb8, quantize_unorm8, sample_texture


def test_texel_centres_return_texels():
    rng = np.random.default_rng(0)
    tex = rng.random((5, 7, 3))
    j, i = np.meshgrid(np.arange(5), np.arange(7), indexing="ij")
    st_ = np.c_[(i.ravel() + 0.5) / 7, (j.ravel() + 0.5) / 5]
    np.testing.assert_allclose(sample_texture(tex, st_), tex.reshape(-1, 3), atol=1e-12)


def test_bilinear_is_linear_between_centres_and_clamped_outside():
    tex = np.arange(4.0).reshape(1, 4, 1)  # one row: 0 1 2 3
    s = np.array([0.0, 0.125, 0.25, 0.375, 1.0, -3.0, 7.0])
    out = sample_texture(tex, np.c_[s, np.full_like(s, 0.5)])[:, 0]
    np.testing.assert_allclose(out, [0.0, 0.0, 0.5, 1.0, 3.0, 0.0, 3.0])


@settings(max_examples=200, deadline=None)
@given(st.floats(-0.5, 1.5), st.floats(-0.5, 1.5), st.integers(1, 9), st.integers(1, 9))
def test_weights_form_a_partition_of_unity(s, t, w, h):
    idx, wt = bilinear_weights(np.array([[s, t]]), w, h)
    assert np.all(wt >= 0) and abs(wt.sum() - 1) < 1e-12
    assert idx.min() >= 0 and idx.max() < w * h


def test_reproduces_affine_functions_inside():
    """Bilinear interpolation is exact for functions affine in (s, t) between centres."""
    h, w = 6, 8
    j, i = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    s_c, t_c = (i + 0.5) / w, (j + 0.5) / h
    tex = (2 * s_c - 3 * t_c + 1)[:, :, None]
    rng = np.random.default_rng(1)
    st_ = np.c_[rng.uniform(0.5 / w, 1 - 0.5 / w, 500), rng.uniform(0.5 / h, 1 - 0.5 / h, 500)]
    np.testing.assert_allclose(sample_texture(tex, st_)[:, 0], 2 * st_[:, 0] - 3 * st_[:, 1] + 1, atol=1e-12)


def test_unorm8_quantisation():
    x = np.array([0.0, 1 / 255, 0.5, 1.0, 1.3, -0.2])
    np.testing.assert_allclose(quantize_unorm8(x) * 255, [0, 1, 128, 255, 255, 0])


def test_log8_has_uniform_relative_precision_over_any_range():
    """Every texel decodes to within half a code step of its logarithm, whatever the
    dynamic range (a linear unorm8 texture would zero everything below 1/510)."""
    rng = np.random.default_rng(4)
    tex = np.exp(rng.uniform(-25.0, 0.0, (8, 8, 3)))  # eleven decades
    tex[0, 0, 1] = 0.0  # zero: floored, still decodable
    tex[:, :, 2] = 0.3  # a constant channel is exact
    codes, lo, span = encode_log8(tex)
    assert codes.dtype == np.uint8 and codes.min() == 0 and codes[..., 0].max() == 255
    dec = np.exp(lo + span * codes / 255.0)
    ok = tex > 0
    assert np.all(np.abs(np.log(dec[ok] / tex[ok])) <= (span / 510 + 1e-12)[np.nonzero(ok)[2]])
    assert span[2] == 0 and np.allclose(dec[..., 2], 0.3)
    assert np.count_nonzero(quantize_unorm8(tex[..., 0]) == 0) > 30  # what log8 avoids
    # a zero texel does not coarsen its channel: it is stored at the channel's floor
    # (LOG8_MAX_SPAN below the maximum) and the others keep their step
    one = np.exp(rng.uniform(-5.0, 0.0, (8, 8, 3)))
    zero = one.copy()
    zero[3, 3] = 0.0
    c1, lo1, s1 = encode_log8(one)
    c0, lo0, s0 = encode_log8(zero)
    assert np.allclose(s0, LOG8_MAX_SPAN) and np.all(s0 < 28)
    keep = np.ones((8, 8), bool)
    keep[3, 3] = False
    dec = np.exp(lo0 + s0 * c0 / 255.0)
    assert np.all(np.abs(np.log(dec[keep] / one[keep])) <= s0 / 510 + 1e-12)
    assert np.allclose(dec[3, 3], np.exp(-LOG8_MAX_SPAN) * one.max(axis=(0, 1)))


def test_srgb8_quantisation_is_monotone_and_keeps_small_values():
    x = np.geomspace(1e-4, 1.0, 2000)
    q = quantize_srgb8(x)
    assert np.all(np.diff(q) >= 0) and q[-1] == 1.0 and quantize_srgb8(np.array([0.0]))[0] == 0.0
    assert np.all(q[x > 2e-3] > 0) and np.max(np.abs(q - x)[x > 0.01] / x[x > 0.01]) < 0.05
