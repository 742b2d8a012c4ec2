"""A fit knows its memory before allocating: absurd requests are refused with what would
fit, a dense solve over the limit falls back to the iterative solver, and sizes parse."""
from __future__ import annotations

import pytest

import brdfactor
from brdfactor.errors import FitError, InputError
from brdfactor.factor import memory
from brdfactor.factor.config import FitConfig
from brdfactor.factor.fit import expected_rows, fit
from brdfactor.factor.system import Problem


def test_estimate_grows_as_the_dense_gram():
    small, big = Problem.make("pqp", "parabolic", 16), Problem.make("pqp", "parabolic", 64)
    n = big.n_unknowns
    assert memory.estimate(big, 1000, "fast") >= 8 * n * n  # at least the Gram
    assert memory.estimate(big, 1000, "fast") > 100 * memory.estimate(small, 1000, "fast") / 1000
    # the iterative solvers hold the rows, not n²: far less at this size
    assert memory.estimate(big, 1000, "qmr") < memory.estimate(big, 1000, "fast") / 100
    assert memory.estimate(big, 10 ** 9, "qmr") > 10 ** 11  # and grow with the samples


def test_absurd_sample_counts_are_refused_before_any_allocation():
    src = brdfactor.open_source("lambert")
    with pytest.raises(FitError, match="more than the limit") as exc:
        fit(src, samples=10 ** 12, progress=False)
    assert "--samples" in str(exc.value) and "--max-memory" in str(exc.value)


def test_dense_solve_over_the_limit_falls_back_to_qmr():
    src = brdfactor.open_source("lambert:albedo=0.5")
    cfg = FitConfig(resolution=24, samples=2000, validation=0)
    prob = Problem.make("pqp", "parabolic", 24)
    dense = memory.estimate(prob, 2000, "fast")
    cap = (dense + memory.estimate(prob, 2000, "qmr")) // 2
    fac = fit(src, cfg, max_memory=cap, progress=False)
    assert fac.report.solver == "qmr" and "iterative qmr" in fac.report.solve["info"]["memory_fallback"]
    assert fit(src, cfg, progress=False).report.solver == "fast"
    with pytest.raises(FitError, match="raise --max-memory"):
        fit(src, cfg, max_memory=1000, progress=False)


def test_expected_rows_counts_rotated_copies():
    curet_like = brdfactor.open_source("lambert")
    assert expected_rows(curet_like, None, FitConfig(samples=1234)) == 1234
    assert expected_rows(curet_like, None, FitConfig()) == 200_000


@pytest.mark.parametrize("text, value", [("8G", 8 << 30), ("512M", 512 << 20), ("1.5GiB", int(1.5 * (1 << 30))),
                                         ("1000", 1000), ("2k", 2048)])
def test_sizes_parse(text, value):
    assert memory.parse_bytes(text) == value


@pytest.mark.parametrize("text", ["", "x", "-1G", "0", "infG", "nan"])
def test_bad_sizes_are_refused(text):
    with pytest.raises(InputError, match="--max-memory"):
        memory.parse_bytes(text)
