"""The named stages of the report and the batch: options, validation, input expansion,
the methods' registry; no import cycle between evaluate and methods."""
import subprocess
import sys

import pytest

from brdfactor.base.registry import Registry
from brdfactor.errors import InputError, SpecError
from brdfactor.evaluation import batch, methods, report


def test_methods_registry():
    assert isinstance(methods.METHODS, Registry)
    assert methods.METHODS.choices[:2] == ("paper", "paper-fast")
    assert methods.get_method("paper") is methods.METHODS["paper"]
    assert "svd1: Kautz–McCool" in methods.METHODS.help()
    with pytest.raises(SpecError, match="unknown method 'nope'; valid choices: .*paper"):
        methods.get_method("nope")
    assert set(methods.COMPARISON_METHODS) <= set(methods.METHODS)
    assert set(report.REPORT_METHODS) <= set(methods.METHODS)


@pytest.mark.parametrize("first", ["brdfactor.evaluation.methods", "brdfactor.evaluation.evaluate",
                                   "brdfactor.evaluation.report"])
def test_no_import_cycle(first):
    """Each module imports on its own, first (a cycle would fail on a partial module)."""
    subprocess.run([sys.executable, "-c", f"import {first}"], check=True)


def test_report_stages_are_the_steps():
    assert tuple(report._STAGES) == report.STEPS


def test_report_options_and_checks(tmp_path):
    assert report.ReportOptions().methods is None and report.ReportOptions().size == 256
    with pytest.raises(InputError, match="no SOURCE"):
        report.build_report([], tmp_path / "r")
    with pytest.raises(InputError, match="16..4096"):
        report.build_report(["lambert"], tmp_path / "r", size=8)
    with pytest.raises(InputError, match="16..4096"):  # options object; keywords override it
        report.build_report(["lambert"], tmp_path / "r", report.ReportOptions(size=8))
    with pytest.raises(InputError, match="16..4096"):
        report.build_report(["lambert"], tmp_path / "r", report.ReportOptions(size=64), size=8)
    with pytest.raises(TypeError):
        report.build_report(["lambert"], tmp_path / "r", sizes=64)
    with pytest.raises(SpecError):  # every spec is opened before anything is written
        report.build_report(["no-such-model"], tmp_path / "r")
    assert list(tmp_path.iterdir()) == []


def test_batch_options_and_checks(tmp_path):
    o = batch.BatchOptions(seed=3, images=("sphere", "venus"))
    assert o.task_options() == {"seed": 3, "validation": 100_000, "images": ["sphere", "venus"],
                                "image_size": 256, "k": 5, "samples": None}
    with pytest.raises(InputError, match="no INPUT"):
        batch.run_batch([], tmp_path / "b", log=lambda m: None)
    with pytest.raises(SpecError, match="unknown image scene 'teapot'"):
        batch.run_batch(["lambert"], tmp_path / "b", batch.BatchOptions(images=("teapot",)))
    with pytest.raises(SpecError, match="unknown method"):
        batch.run_batch(["lambert"], tmp_path / "b", methods="nope")
    with pytest.raises(TypeError):
        batch.run_batch(["lambert"], tmp_path / "b", worker=0)
    assert list(tmp_path.iterdir()) == []


def test_expand_inputs_specs_and_key_clashes(tmp_path):
    (tmp_path / "notes.md").write_text("#")
    mats, notes = batch.expand_inputs(["lambert", "ggx:alpha=0.1", "ggx: alpha=0.1", tmp_path])
    assert [(m.key, m.dataset) for m in mats] == [("lambert", "analytic"), ("ggx_alpha=0.1", "analytic"),
                                                  ("ggx_alpha=0.1-2", "analytic")]  # a clash of keys
    assert notes == [f"skipped {tmp_path / 'notes.md'}: documentation/metadata file",
                     f"{tmp_path}: no MERL / RGL / Neural-BRDF / CURET file found"]
