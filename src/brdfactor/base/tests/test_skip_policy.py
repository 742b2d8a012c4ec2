"""The CI skip policy (brdfactor/conftest.py, brdfactor/testing.py): with
BRDFACTOR_REQUIRE_SHARED=1 every skip fails — in a test, in a fixture, by a skipif
mark, or of a whole module at collection (module-level importorskip) — except the
reasons listed in EXPECTED_SKIPS; without it skips stay skips."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import pytest

from brdfactor import testing

ITEMS = '''
import pytest

@pytest.fixture
def adapter():
    pytest.skip("no wgpu adapter: none here")

def test_ok():
    pass

def test_skip_call():
    pytest.skip("the widget is not installed")

@pytest.mark.skipif(True, reason="glslangValidator is not installed")
def test_skipif_mark():
    pass

def test_skip_fixture(adapter):
    pass

def test_expected():
    pytest.skip("lambert does not claim reciprocity")

@pytest.mark.xfail(reason="known", strict=True)
def test_xfail():
    assert False
'''

MODULE = '''
import pytest

pytest.importorskip("brdfactor_no_such_module_for_the_policy_test")

def test_never_collected():
    pass
'''


def _run(tmp_path, require: bool) -> dict:
    """Run a small suite in a fresh pytest with the policy plugin; -> {test name: outcome}."""
    (tmp_path / "test_items.py").write_text(textwrap.dedent(ITEMS))
    (tmp_path / "test_module_skip.py").write_text(textwrap.dedent(MODULE))
    xml = tmp_path / f"out{int(require)}.xml"
    env = {k: v for k, v in os.environ.items() if k != testing.REQUIRE_ENV}
    if require:
        env[testing.REQUIRE_ENV] = "1"
    r = subprocess.run([sys.executable, "-m", "pytest", "-p", "brdfactor.conftest", "-p", "no:cacheprovider",
                        "--continue-on-collection-errors", "-q", f"--junitxml={xml}", "--rootdir", str(tmp_path),
                        str(tmp_path)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert xml.exists(), r.stdout + r.stderr
    out = {}
    for case in ET.parse(xml).getroot().iter("testcase"):
        kids = {c.tag for c in case}
        kind = ("failed" if "failure" in kids or "error" in kids else
                "skipped" if "skipped" in kids else "passed")
        out[case.get("name")] = kind
    return out


def test_in_ci_every_unexpected_skip_fails(tmp_path):
    got = _run(tmp_path, require=True)
    assert got["test_ok"] == "passed"
    for name in ("test_skip_call", "test_skipif_mark", "test_skip_fixture"):
        assert got[name] == "failed", (name, got)
    assert got["test_expected"] == "skipped"  # listed in EXPECTED_SKIPS
    assert got["test_xfail"] == "skipped"  # an expected failure is not a skip (junit lists it as skipped)
    # the module skipped at collection (importorskip) is a collection error
    assert got["test_module_skip"] == "failed", got


def test_outside_ci_skips_stay_skips(tmp_path):
    got = _run(tmp_path, require=False)
    assert got["test_ok"] == "passed"
    for name in ("test_skip_call", "test_skipif_mark", "test_skip_fixture", "test_expected"):
        assert got[name] == "skipped", (name, got)
    assert "test_module_skip" not in got or got["test_module_skip"] == "skipped", got


def test_helpers_skip_or_fail(monkeypatch):
    """unavailable() and shared_path(): skip normally, fail in CI."""
    monkeypatch.delenv(testing.REQUIRE_ENV, raising=False)
    with pytest.raises(pytest.skip.Exception, match="widget"):
        testing.unavailable("widget is absent")
    with pytest.raises(pytest.skip.Exception, match="absent"):
        testing.shared_path("no-such-folder-anywhere", "x.dat")
    monkeypatch.setenv(testing.REQUIRE_ENV, "1")
    with pytest.raises(pytest.fail.Exception, match="widget"):
        testing.unavailable("widget is absent")
    with pytest.raises(pytest.fail.Exception, match="absent"):
        testing.shared_path("no-such-folder-anywhere", "x.dat")
    assert testing.expected_skip("ward does not claim reciprocity")
    assert not testing.expected_skip("h5py is not installed")
