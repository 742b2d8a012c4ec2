"""The models are discovered, open from specs, and are listed by ``brdfactor sources``."""
from __future__ import annotations

import json

import numpy as np
import pytest

import brdfactor
from brdfactor.base.model import AnalyticModel
from brdfactor.cli.main import main
from brdfactor.errors import SpecError
from brdfactor.registry import models, presets

from ._cases import MODEL_NAMES, PRESET_NAMES


def test_all_models_and_presets_are_registered():
    assert set(MODEL_NAMES) <= set(models())
    assert set(PRESET_NAMES) <= set(presets())
    for name in models():
        cls = models()[name]
        assert issubclass(cls, AnalyticModel) and cls.reference and cls.__doc__
        assert all(p.doc for p in cls.PARAMS)


def test_open_source_with_model_spec():
    src = brdfactor.open_source("ggx:alpha=0.3")
    assert src.model_name == "ggx" and src.alpha == 0.3
    np.testing.assert_array_equal(src.f0, [0.95, 0.64, 0.54])
    src = brdfactor.open_source("ggx", alpha=0.2, kd="0.5/0.4/0.3", ks=0.5)
    np.testing.assert_array_equal(src.kd, [0.5, 0.4, 0.3])


def test_preset_opens_and_overrides():
    sat = brdfactor.open_source("satin")
    assert sat.name == "satin" and sat.model_name == "poulin-fournier" and not sat.isotropic
    tinted = brdfactor.open_source("satin:kd=0.7/0.5/0.3")
    np.testing.assert_array_equal(tinted.kd, [0.7, 0.5, 0.3])
    assert tinted.d == sat.d


def test_unknown_model_lists_choices():
    with pytest.raises(SpecError) as exc:
        brdfactor.open_source("gxx")
    assert "ggx" in str(exc.value) and "satin" in str(exc.value)


def test_sources_lists_models_parameters_and_presets(capsys):
    assert main(["sources"]) == 0
    out = capsys.readouterr().out
    for name in MODEL_NAMES + PRESET_NAMES:
        assert name in out
    assert "Poulin" in out and "alpha=0.3 in [0.001, 1]" in out and "(RGB)" in out
    assert main(["sources", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(MODEL_NAMES) <= set(data["models"]) and data["presets"]["satin"]["model"] == "poulin-fournier"
    assert data["models"]["ward"]["params"]["alpha_x"]["range"] == [0.01, 1.0]
