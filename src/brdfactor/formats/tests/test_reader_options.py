"""Reader options through the spec (``PATH?name=value,...``): every format's ``options``
is well formed, listed by ``brdfactor sources``, validated, and reaches the reader."""
from __future__ import annotations

import json

import numpy as np
import pytest

from brdfactor.cli.main import main
from brdfactor.directions import sample_pairs
from brdfactor.errors import SpecError
from brdfactor.formats.merl2003 import write_merl
from brdfactor.registry import FILE_FORMATS, FormatOption, open_source, parse_reader_options, split_file_spec
from brdfactor.testing import shared_path


@pytest.mark.parametrize("name", FILE_FORMATS.choices)
def test_options_are_well_formed(name):
    for opt, o in (FILE_FORMATS[name].options or {}).items():
        assert isinstance(o, FormatOption) and opt.isidentifier()
        assert o.default in o.values and o.help and all(isinstance(v, str) for v in o.values)


def test_sources_lists_the_options(capsys):
    assert main(["sources"]) == 0
    out = capsys.readouterr().out
    assert "?lookup=trilinear|nearest" in out and "?phi_d=symmetric|fold|raw" in out
    assert main(["sources", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["formats"]["merl"]["options"]["lookup"]["values"] == ["trilinear", "nearest"]
    assert d["formats"]["curet"]["options"] == {}


@pytest.fixture(scope="module")
def merl_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("merl") / "ggx.binary"
    write_merl(open_source("ggx:alpha=0.3"), path)
    return path


def test_merl_lookup_option(merl_file):
    tri, near = open_source(str(merl_file)), open_source(f"{merl_file}?lookup=nearest")
    assert (tri.interpolation, near.interpolation) == ("trilinear", "nearest")
    wi, wo = sample_pairs(200, seed=2)
    np.testing.assert_array_equal(near.eval(wi, wo), tri.with_interpolation("nearest").eval(wi, wo))
    assert open_source(f"{merl_file}?lookup=trilinear").interpolation == "trilinear"
    with pytest.raises(SpecError, match="valid values: trilinear, nearest"):
        open_source(f"{merl_file}?lookup=cubic")


def test_nbrdf_phi_d_option():
    path = shared_path("merl-nbrdf", "brass.h5")
    for mode in ("symmetric", "fold", "raw"):
        src = open_source(f"{path}?phi_d={mode}")
        assert src.phi_d == mode and src.reciprocal == (mode != "raw")
    assert open_source(str(path)).phi_d == "symmetric"
    with pytest.raises(SpecError, match=r"no option 'lookup'; valid: phi_d=\{symmetric\|fold\|raw\}"):
        open_source(f"{path}?lookup=nearest")


def test_options_combine_with_a_member_in_either_order():
    dat = shared_path("curet", "abrdf.dat")
    assert split_file_spec(f"{dat}?a=1#5") == (dat, "5", "a=1")
    assert split_file_spec(f"{dat}#5?a=1") == (dat, "5", "a=1")
    assert split_file_spec(str(dat)) == (dat, None, None)
    assert split_file_spec("ggx:alpha=0.2") is None
    assert open_source(f"{dat}#5").number == 5


def test_a_file_whose_name_holds_the_separators_is_taken_whole(tmp_path, merl_file):
    odd = tmp_path / "a#b?c.binary"
    odd.write_bytes(merl_file.read_bytes())
    assert open_source(str(odd)).interpolation == "trilinear"
    assert open_source(f"{odd}?lookup=nearest").interpolation == "nearest"


def test_parse_reader_options_errors():
    fmt = FILE_FORMATS["merl"]
    assert parse_reader_options(fmt, None) == {}
    assert parse_reader_options(fmt, "lookup=nearest") == {"lookup": "nearest"}
    for text, msg in (("", "nothing after"), ("lookup", "not name=value"), ("x=1", "no option 'x'"),
                      ("lookup=nearest,lookup=trilinear", "given twice")):
        with pytest.raises(SpecError, match=msg):
            parse_reader_options(fmt, text, "x.binary?" + text)
