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
