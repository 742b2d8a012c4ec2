"""The suite's skip policy in CI (``BRDFACTOR_REQUIRE_SHARED=1``, set by ``.ci/run``).

There, a skip means that something the suite is meant to check was not checked: a
missing shared-data file, program, adapter or optional package. So every skip is turned
into a failure, whether it happens in a test (``pytest.skip``, ``skipif`` marks,
fixtures) or while collecting a module (module-level ``pytest.importorskip`` or
``pytest.skip(allow_module_level=True)``), unless its reason matches one of
:data:`brdfactor.testing.EXPECTED_SKIPS`. Outside CI skips stay skips.
"""
from __future__ import annotations

import pytest

from brdfactor.testing import REQUIRE_ENV, expected_skip, required


def _reason(longrepr) -> str:
    if isinstance(longrepr, tuple) and len(longrepr) == 3:  # (path, lineno, "Skipped: why")
        return str(longrepr[2])
    return str(longrepr)


def _unexpected(rep) -> str | None:
    """The skip reason of report *rep* when it must fail in CI, else None."""
    if not required() or not rep.skipped or hasattr(rep, "wasxfail"):
        return None
    reason = _reason(rep.longrepr)
    return None if expected_skip(reason) else reason


def _fail(rep, where: str, reason: str) -> None:
    rep.outcome = "failed"
    rep.longrepr = (f"{where} skipped with {REQUIRE_ENV}=1 ({reason}); a skip in CI is a failure "
                    f"unless its reason is listed in brdfactor.testing.EXPECTED_SKIPS")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    reason = _unexpected(rep)
    if reason is not None:
        _fail(rep, f"test {item.nodeid}", reason)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    rep = outcome.get_result()
    reason = _unexpected(rep)
    if reason is not None:
        _fail(rep, f"module {collector.nodeid}", reason)
