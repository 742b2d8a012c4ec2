"""The shared ``WxH`` parser of ``render``, ``view``, ``demo`` and ``bench render``."""
import argparse

import pytest

from brdfactor.cli._options import parse_size
from brdfactor.errors import SpecError


def test_parse_size():
    assert parse_size("1280x1024") == (1280, 1024)
    assert parse_size("64X48") == (64, 48)
    assert parse_size("16x16", minimum=16) == (16, 16)


@pytest.mark.parametrize("text, words", [("12by12", "expected WIDTHxHEIGHT"), ("1x2x3", "expected WIDTHxHEIGHT"),
                                         ("0x10", "within 1..8192"), ("9000x10", "within 1..8192")])
def test_parse_size_errors_name_the_option_and_form(text, words):
    with pytest.raises(SpecError, match="--size") as exc:
        parse_size(text)
    assert words in str(exc.value)


def test_parse_size_minimum_and_option_name():
    with pytest.raises(SpecError, match=r"--window '8x8': width and height must be within 16\.\.8192"):
        parse_size("8x8", "--window", minimum=16)


def test_bench_render_checks_before_any_gpu_work():
    from brdfactor.bench import render
    from brdfactor.errors import InputError

    p = argparse.ArgumentParser()
    render.add_arguments(p)
    with pytest.raises(SpecError, match="--size '8x8'"):
        render.run(p.parse_args(["--size", "8x8"]))
    assert render._light_counts(p.parse_args(["--lights", "1, 4,8"])) == [1, 4, 8]
    for bad in (["--lights", "a"], ["--lights", "0"], ["--frames", "0"]):
        with pytest.raises(InputError):
            render._light_counts(p.parse_args(bad))
