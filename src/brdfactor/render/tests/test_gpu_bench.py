"""``bench render`` smoke run: tiny frames, all three modes, the JSON keys."""
import argparse

import pytest

pytestmark = [pytest.mark.gpu, pytest.mark.slow]


def test_bench_render_smoke(capsys):
    from brdfactor.bench import render

    from .scenes import gpu_or_skip

    gpu_or_skip()
    p = argparse.ArgumentParser()
    render.add_arguments(p)
    args = p.parse_args(["--frames", "2", "--size", "64x48", "--mesh", "sphere", "--lights", "1,8"])
    res = render.run(args)
    for key in ("fps_factored", "fps_factored_unorm8", "fps_lambert", "fps_tabulated", "ratio_factored_lambert",
                "ratio_factored_unorm8_lambert"):
        assert set(res[key]) == {"1", "8"} and all(v > 0 for v in res[key].values())
    assert res["storage_bytes"]["tabulated"] == 90 * 90 * 180 * 3 * 2
    # log8 (default): 8-bit texels + alpha + bias/span per texture; unorm8 without the latter
    assert res["storage_bytes"]["factored"] == 2 * 32 * 32 * 3 + 12 + 2 * 24
    assert res["storage_bytes"]["factored_unorm8"] == 2 * 32 * 32 * 3 + 12
    assert res["modes"]["factored"] == "log8" and res["modes"]["factored_unorm8"] == "unorm8"
    assert 0 < res["coverage"] < 1
    out = capsys.readouterr().out
    assert "factored/lambert" in out and "storage" in out
