"""Shared test set-up. On CI (GLCONFORM_REQUIRE_GL=1) a test skipped because a library is missing fails instead:
CI installs everything, so such a skip would hide a broken install step."""

import os

import pytest


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if os.environ.get("GLCONFORM_REQUIRE_GL") == "1" and report.skipped and not hasattr(report, "wasxfail"):
        reason = str(report.longrepr[-1]) if isinstance(report.longrepr, tuple) else str(report.longrepr)
        if "install" in reason.lower():
            report.outcome = "failed"
            report.longrepr = f"skipped for a missing library, but CI installs every library: {reason}"
