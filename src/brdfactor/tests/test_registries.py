"""Every registry of brdfactor is the one Registry type and behaves the same: a mapping
whose unknown names raise an error listing the valid ones, with choices and help."""
from __future__ import annotations

import pytest

from brdfactor.base.registry import Registry
from brdfactor.baselines import BASELINES, PARAMS
from brdfactor.errors import SpecError
from brdfactor.evaluation.methods import METHODS
from brdfactor.factor.layouts import LAYOUTS
from brdfactor.factor.maps import MAPS
from brdfactor.factor.solvers import SOLVERS
from brdfactor.registry import FILE_FORMATS, MODELS, PRESETS
from brdfactor.render.envmaps import ENVIRONMENTS
from brdfactor.render.meshes import BUILTIN as MESHES

REGISTRIES = {"maps": MAPS, "layouts": LAYOUTS, "solvers": SOLVERS, "formats": FILE_FORMATS, "models": MODELS,
              "presets": PRESETS, "baselines": BASELINES, "parameterisations": PARAMS, "methods": METHODS,
              "meshes": MESHES, "environments": ENVIRONMENTS}


@pytest.mark.parametrize("name", sorted(REGISTRIES))
def test_registry_is_a_mapping_with_choices_and_help(name):
    reg = REGISTRIES[name]
    assert isinstance(reg, Registry)
    assert reg.choices and list(reg) == list(reg.choices) and len(reg) == len(reg.choices)
    for key in reg.choices:
        assert key in reg and reg[key] is reg.get(key)
    lines = reg.help().splitlines()
    assert len(lines) == len(reg) and all(line.split(":")[0] in reg for line in lines)
    assert all(reg.describe(key) for key in reg.choices), f"{name}: an entry without a description"


@pytest.mark.parametrize("name", sorted(REGISTRIES))
def test_unknown_names_list_the_valid_ones(name):
    reg = REGISTRIES[name]
    with pytest.raises(SpecError) as exc:
        reg["no-such-entry"]
    assert "no-such-entry" in str(exc.value)
    assert all(key in str(exc.value) for key in reg.choices)
    with pytest.raises(KeyError):  # a mapping's contract too
        reg["no-such-entry"]
    assert reg.get("no-such-entry") is None and "no-such-entry" not in reg


def test_registering_a_name_twice_is_refused():
    reg = Registry("thing", key=lambda e: e[0])
    reg.register(("a", 1))
    with pytest.raises(SpecError, match="registered twice"):
        reg.register(("a", 2))
