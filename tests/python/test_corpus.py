"""The malformed-input corpus (tests/corpus/*.toml): each case is a command line, the files it
reads and its expected outcome. An error must be a clean failure: a non-zero exit (never a
signal), one `error: ...` line on stderr containing the expected text, within the time limit.
A success must exit 0 with every expected output written and free of NaN/inf (and the expected
warning on stderr, where the case names one). scripts/sanitize.sh runs this file against a CLI
built with ASan + UBSan: any sanitizer report fails the case."""

import os
import subprocess
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11: tomli, a declared test dependency (requirements-dev)
    import tomli as tomllib

ROOT = Path(os.environ.get("CTRFORCE_SOURCE_DIR", Path(__file__).resolve().parents[2]))
CASES = sorted((ROOT / "tests" / "corpus").glob("*.toml"))


def test_the_corpus_is_there():
    assert len(CASES) >= 30


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_corpus_case(cli, tmp_path, path):
    case = tomllib.loads(path.read_text())
    for name, text in case.get("files", {}).items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    args = [a.replace("{root}", str(ROOT)) for a in case["args"]]
    p = subprocess.run([cli, *args], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert p.returncode >= 0, f"killed by signal {-p.returncode}: {p.stderr}"
    # Under scripts/sanitize.sh a sanitizer report exits 86; never a clean error.
    assert p.returncode != 86 and "Sanitizer" not in p.stderr and "runtime error:" not in p.stderr, p.stderr
    if case["expect"] == "error":
        assert p.returncode != 0, f"exit 0 for bad input: {p.stdout[:200]}"
        lines = p.stderr.strip().splitlines()
        assert lines and lines[-1].startswith("error: "), p.stderr
        assert case["stderr"] in lines[-1], p.stderr
        assert "nan" not in p.stdout.lower()
        return
    assert p.returncode == 0, p.stderr
    if "stderr" in case:  # a warning
        assert case["stderr"] in p.stderr, p.stderr
    if "stdout" in case:
        assert p.stdout.startswith(case["stdout"]), p.stdout[:200]
    for name in case.get("absent", []):
        assert not (tmp_path / name).exists(), f"{name} was created"
    for name in case.get("outputs", []):
        text = (tmp_path / name).read_text()
        assert "nan" not in text.lower() and "inf" not in text.lower(), text[:300]
        if name in case.get("rows", {}):
            assert len(text.strip().splitlines()) == case["rows"][name] + 1  # + the header
