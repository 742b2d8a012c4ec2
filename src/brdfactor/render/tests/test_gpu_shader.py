"""The generated WGSL BRDF function, evaluated on the GPU at random direction pairs,
against ``FactoredBRDF.eval`` with the same texture quantisation — every registered
layout (LAYOUTS) and map (MAPS, at its default shrink and at another). The error
allowed per texture lookup is TOL["gpu_lookup_*"] (absolute), which bounds the
product's error factor by factor."""
import numpy as np
import pytest

from brdfactor.directions import sample_pairs
from brdfactor.factor import LAYOUTS, MAPS, FactoredBRDF, get_layout
from brdfactor.factor.texture import quantize_float16, quantize_unorm8
from brdfactor.testing import TOL

from .scenes import gpu_or_skip, map_texture, smooth_texture

pytestmark = pytest.mark.gpu


def map_specs() -> list:
    """Every registered map at its default shrink, and at a shrink it does not default to."""
    return [*MAPS.choices, *(f"{m}:shrink={0.875 if MAPS[m].default_shrink == 1 else 1}" for m in MAPS.choices)]


def product_bound(fac, wi, wo, quantize, delta):
    """|f_gpu - f_cpu| <= α (Π (T_j + δ) - Π T_j) for lookups T_j each off by <= δ;
    for a log model, lookups of codes (log8) off by <= δ: f (exp(Σ_j span_j δ) - 1), and
    of log T (float16) off by <= δ (|log T| + 1): the same with the range of log T."""
    terms = fac.layout.term_of_factor()
    if fac.interpolation == "log":
        f = fac.eval(wi, wo, quantize=quantize)
        if quantize == "log8":
            spans = [span for _, _, span in fac.log8()]
        else:
            spans = [np.abs(lt).max(axis=(0, 1)) + 1.0 for lt in fac.log_textures()]
        s = np.max([sum(spans[t] for (_, t), kk in zip(fac.layout.factors, terms) if kk == k)
                    for k in range(fac.layout.n_terms)], axis=0)  # the worst term bounds every term
        return (f - fac.kd) * np.expm1(s * delta) + 1e-5 * f  # + float32 arithmetic (exp included)
    q = quantize_unorm8 if quantize == 8 else quantize_float16
    texs = [q(t) for t in fac.textures]
    hi = np.ones((fac.layout.n_terms, wi.shape[0], 3))
    lo = np.ones((fac.layout.n_terms, wi.shape[0], 3))
    for k, (t, idx, w) in zip(terms, fac.lookups(wi, wo)):
        v = np.einsum("nk,nkc->nc", w, texs[t].reshape(-1, 3)[idx])
        hi[k] *= v + delta
        lo[k] *= v
    a = fac.alphas[:, None, :]
    return (a * (hi - lo)).sum(axis=0) + 1e-5 * ((a * lo).sum(axis=0) + fac.kd)  # + float32 arithmetic


@pytest.mark.parametrize("layout", LAYOUTS.choices)
@pytest.mark.parametrize("map_spec", map_specs())
@pytest.mark.parametrize("interpolation, texture_format",
                         [("log", "log8"), ("log", "float16"), ("linear", "unorm8"), ("linear", "float16")])
def test_wgsl_function_is_the_model(layout, map_spec, interpolation, texture_format):
    gpu_or_skip()
    from brdfactor.render.evaluate import gpu_eval

    n_tex = get_layout(layout).n_textures
    fac = FactoredBRDF([map_texture(map_spec, 10 + 6 * k, 10 + k) for k in range(n_tex)], [3.0, 2.0, 1.5],
                       layout, map_spec, interpolation=interpolation)
    wi, wo = sample_pairs(4000, seed=3)
    # include the poles and grazing directions (concentric and d at their singular points)
    wi[:3] = [[0, 0, 1], [0, 0, 1], [1e-3, 0, 1]]
    wo[:3] = [[0, 0, 1], [0.6, 0.0, 0.8], [0, 0, 1]]
    wi[:3] /= np.linalg.norm(wi[:3], axis=1, keepdims=True)
    quant = {"unorm8": 8, "float16": 16, "log8": "log8"}[texture_format]
    f_gpu = gpu_eval(fac, wi, wo, texture_format=texture_format)
    f_cpu = fac.eval(wi, wo, quantize=quant)
    assert np.all(np.isfinite(f_gpu))
    bound = product_bound(fac, wi, wo, quant, TOL[f"gpu_lookup_{texture_format}"])
    err = np.abs(f_gpu - f_cpu)
    assert np.all(err <= bound), f"worst excess {np.max(err - bound):.3g} at {np.argmax((err - bound).max(1))}"


@pytest.mark.parametrize("layout, maps", [("pqpd+pqpd", ["polar", "polar_sqrt", "polar"] * 2),
                                          # fit --auto's usual choice: 3 terms, 9 textures (the most)
                                          ("pqpd+pqpd+pqpd", ["polar", "polar_sqrt", "polar"] * 3),
                                          ("pqpd+hd", ["polar", "polar_sqrt", "concentric", "parabolic", "polar"]),
                                          ("pqpd+hd", ["polar", "polar_sqrt", "polar", "polar_sqrt", "concentric"]),
                                          ("pqp+pqp+pp", "parabolic")])
@pytest.mark.parametrize("interpolation, texture_format", [("log", "log8"), ("log", "float16"), ("linear", "unorm8")])
@pytest.mark.parametrize("kd", [None, [0.05, 0.2, 0.01]])
def test_wgsl_function_of_a_sum_with_kd_is_the_model(layout, maps, interpolation, texture_format, kd):
    """kd + Σ_k α_k ∏ T: the additive diffuse term and sums of products, on the GPU as in Python."""
    gpu_or_skip()
    from brdfactor.render.evaluate import gpu_eval

    lay = get_layout(layout)
    maps = maps if isinstance(maps, list) else [maps] * lay.n_textures
    fac = FactoredBRDF([map_texture(m, 10 + 2 * k, 30 + k) for k, m in enumerate(maps)],
                       [[3.0, 2.0, 1.5], [0.5, 1.0, 2.0], [1.0, 1.0, 1.0]][:lay.n_terms], layout, maps,
                       interpolation=interpolation, kd=kd)
    wi, wo = sample_pairs(4000, seed=5)
    quant = {"unorm8": 8, "float16": 16, "log8": "log8"}[texture_format]
    f_gpu = gpu_eval(fac, wi, wo, texture_format=texture_format)
    f_cpu = fac.eval(wi, wo, quantize=quant)
    if kd is not None:  # the diffuse term is there, on both sides
        assert np.all(f_cpu >= np.asarray(kd)) and np.all(f_gpu >= np.asarray(kd) * (1 - 1e-6))
    bound = product_bound(fac, wi, wo, quant, TOL[f"gpu_lookup_{texture_format}"])
    err = np.abs(f_gpu - f_cpu)
    assert np.all(err <= bound), f"worst excess {np.max(err - bound):.3g} at {np.argmax((err - bound).max(1))}"


def test_horizon_rule_and_bound_is_tight_enough():
    """Below the horizon the function is 0; and the bound rejects a wrong map."""
    gpu_or_skip()
    from brdfactor.render.evaluate import gpu_eval

    fac = FactoredBRDF([smooth_texture(16, 1), smooth_texture(16, 2)], 1.0, "pqp", "parabolic")
    wi, wo = sample_pairs(500, seed=4)
    below = wi.copy()
    below[:, 2] *= -1
    assert np.all(gpu_eval(fac, below, wo) == 0)
    assert np.all(gpu_eval(fac, wi, below) == 0)
    other = FactoredBRDF(fac.textures, 1.0, "pqp", "concentric")
    err = np.abs(gpu_eval(fac, wi, wo, texture_format="float16") - other.eval(wi, wo, quantize=16))
    assert np.mean(err > product_bound(other, wi, wo, 16, TOL["gpu_lookup_float16"])) > 0.5
    # the log8 bound, likewise: it rejects the transposed textures of a log model
    log = FactoredBRDF(fac.textures, 1.0, "pqp", "parabolic", interpolation="log")
    wrong = FactoredBRDF([t.transpose(1, 0, 2) for t in fac.textures], 1.0, "pqp", "parabolic",
                         interpolation="log")
    err = np.abs(gpu_eval(log, wi, wo) - wrong.eval(wi, wo, quantize="log8"))  # default: log8
    assert np.mean(err > product_bound(wrong, wi, wo, "log8", TOL["gpu_lookup_log8"])) > 0.5
