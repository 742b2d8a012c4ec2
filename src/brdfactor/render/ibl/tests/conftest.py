"""Models shared by the real-time IBL tests: a fitted anisotropic satin and a planted
isotropic product on polar maps (module scope: fitted once per test module)."""
import pytest

import brdfactor
from brdfactor.factor.model import FactoredBRDF

from ...tests.scenes import map_texture


@pytest.fixture(scope="module")
def satin():
    return brdfactor.fit("satin", resolution=16, samples=20000, validation=0, progress=False)


@pytest.fixture(scope="module")
def isotropic():
    """An isotropic factored model: p(θ)·q(θh)·p(θ) on polar maps."""
    return FactoredBRDF([map_texture("polar", 16, 1, 0.3), map_texture("polar", 16, 2, 0.05)], [0.6, 0.5, 0.4],
                        "pqp", "polar", interpolation="log")
