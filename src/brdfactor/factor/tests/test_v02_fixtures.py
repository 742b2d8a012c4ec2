"""Refactoring keeps the numbers: fits made by brdfactor 0.2.0 (commit 41b5dfd) are
reproduced bit for bit.

Each fixture in ``fixtures/`` was written by 0.2.0 with the recipe next to its name
below (fewer than one accumulation chunk of rows, so the sum order does not depend on
the number of threads); the test re-runs the recipe with today's code and compares
the textures and α exactly, and checks that today's reader loads the old file with
the same layout, maps and interpolation.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfactor import fit
from brdfactor.factor.io import load
from brdfactor.testing import shared_path

HERE = Path(__file__).parent / "fixtures"

RECIPES = {
    "satin_pqp": ("satin", dict(layout="pqp", resolution=16, samples=20000, validation=2000, seed=3)),
    "ggxaniso_pqr": ("ggx-aniso", dict(layout="pqr", map="concentric", resolution=[8, 16, 8], samples=20000,
                                       validation=2000, seed=3)),
    "satin_hd_linear_refine": ("satin", dict(layout="hd", interpolation="linear", refine=1, lam=0.01,
                                             resolution=16, samples=20000, validation=2000, seed=3)),
    "curet5_hd_auto": ("curet/abrdf.dat#5", dict(layout="hd", resolution=8, lam="auto", weights="solid-angle",
                                                  seed=1, lam_grid=[0.01, 0.1, 1.0], cv=3)),
}


@pytest.mark.parametrize("name", sorted(RECIPES))
def test_fit_is_bit_identical_to_v020(name):
    spec, kw = RECIPES[name]
    if spec.startswith("curet/"):
        path, member = spec.split("#")
        spec = f"{shared_path(*path.split('/'))}#{member}"
    old = load(HERE / f"{name}.bfac")
    new = fit(spec, progress=False, **kw)
    assert new.layout.to_dict() == old.layout.to_dict()
    assert [m.spec() for m in new.maps] == [m.spec() for m in old.maps]
    assert new.interpolation == old.interpolation
    assert np.array_equal(new.alpha, old.alpha), (new.alpha, old.alpha)
    assert len(new.textures) == len(old.textures)
    for a, b in zip(new.textures, old.textures):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert np.array_equal(a, b)
    assert new.meta["lam"] == old.meta["lam"]
