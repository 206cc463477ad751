import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(os.environ.get("CTRFORCE_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def table2_path():
    return str(ROOT / "robots" / "paper_table2.toml")


@pytest.fixture(scope="session")
def table1_path():
    return str(ROOT / "robots" / "paper_table1.toml")


@pytest.fixture(scope="session")
def cli():
    exe = os.environ.get("CTRFORCE_CLI") or shutil.which("ctrforce")
    if not exe:
        pytest.fail("ctrforce executable not found (set CTRFORCE_CLI or install the package)")
    return exe


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "optional(feature): a test of a feature that is optional by design; only these may skip"
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A skip is a failure unless the test is marked optional: a missing test dependency must not
    pass the run silently (requirements-dev.txt installs every one)."""
    outcome = yield
    report = outcome.get_result()
    if report.skipped and item.get_closest_marker("optional") is None and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        report.outcome = "failed"
        report.longrepr = f"skipped, but not marked optional: {reason} (a declared dependency missing?)"


def pytest_terminal_summary(terminalreporter):
    """The counts, for the test command's summary (scripts/test.sh prints the file)."""
    path = os.environ.get("CTRFORCE_TEST_SUMMARY")
    if not path:
        return
    counts = {k: len(terminalreporter.stats.get(k, [])) for k in ("passed", "failed", "skipped", "error")}
    with open(path, "w") as f:
        f.write("pytest: " + ", ".join(f"{v} {k}" for k, v in counts.items()) + " (skips: tests marked optional)\n")
