"""``brdfactor fit``: writes a loadable factor file and a summary; bad input writes nothing."""
import re

import numpy as np

from brdfactor.cli.main import main
from brdfactor.directions import sample_pairs


def test_cli_fit_writes_a_loadable_file(tmp_path, capsys):
    from brdfactor.factor.io import load

    out = tmp_path / "lambert.bfac"
    rc = main(["fit", "lambert:albedo=0.5/0.4/0.3", "-o", str(out), "--samples", "4000", "--resolution", "8",
               "--validation", "1000", "--lam", "0.05", "--seed", "2", "--no-progress"])
    assert rc == 0 and out.is_file()
    text = capsys.readouterr().out
    assert "rel RMS" in text and "alpha (RGB)" in text and "wrote" in text
    # the trimmed relative RMS beside the full one, on every error line
    err_lines = [ln for ln in text.splitlines() if "rel RMS" in ln]
    assert err_lines and all(re.search(r"rel RMS \S+ \(trimmed \S+\)  log RMSE", ln) for ln in err_lines)
    fac = load(out)
    wi, wo = sample_pairs(500, seed=1)
    # a Lambertian BRDF is exactly representable: constant textures
    np.testing.assert_allclose(fac.eval(wi, wo), np.broadcast_to(np.array([0.5, 0.4, 0.3]) / np.pi, (500, 3)),
                               rtol=1e-6)
    assert fac.meta["lam"] == 0.05 and fac.meta["seed"] == 2


def test_cli_fit_error_writes_no_file(tmp_path, capsys):
    out = tmp_path / "none.bfac"
    rc = main(["fit", "lambert:albedo=0", "-o", str(out), "--samples", "500", "--resolution", "4",
               "--no-progress"])
    assert rc == 2 and not out.exists()
    assert "no valid sample" in capsys.readouterr().err


def test_cli_fit_rejects_bad_options(tmp_path, capsys):
    out = tmp_path / "x.bfac"
    assert main(["fit", "lambert", "-o", str(out), "--solver", "nope", "--no-progress"]) == 2
    assert "valid choices" in capsys.readouterr().err
    assert main(["fit", "lambert", "-o", str(out), "--lam", "-1", "--no-progress"]) == 2
    assert main(["fit", "lambert", "-o", str(out), "--resolution", "8,x", "--no-progress"]) == 2
    assert not out.exists()


def test_cli_fit_help_lists_every_registered_choice(capsys):
    """The options are built from FitConfig and the registries: a new layout or solver
    appears in --help without touching the CLI."""
    import pytest

    from brdfactor.factor.config import cli_options
    from brdfactor.factor.layouts import LAYOUTS
    from brdfactor.factor.maps import MAPS
    from brdfactor.factor.solvers import SOLVERS

    with pytest.raises(SystemExit):
        main(["fit", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in (*LAYOUTS.choices, *SOLVERS.choices, *MAPS.choices):
        assert name in text
    for f, _ in cli_options():
        assert "--" + f.name.replace("_", "-") in text


def test_cli_fit_says_when_the_fit_is_poor_and_what_helps(tmp_path, capsys):
    """A poor validation error is pointed out with the options that usually help; a good
    fit prints no such note."""
    out = tmp_path / "s.bfac"
    assert main(["fit", "satin", "-o", str(out), "--samples", "6000", "--resolution", "8", "--validation", "2000",
                 "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "validation error is high" in text and "--lam auto" in text and "--resolution 64" in text
    assert "--auto (the representation of least held-out error" in text
    assert main(["fit", "lambert", "-o", str(out), "--samples", "2000", "--resolution", "4", "--validation", "500",
                 "--no-progress"]) == 0
    assert "validation error is high" not in capsys.readouterr().out
