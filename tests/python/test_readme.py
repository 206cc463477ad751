"""The README's Python examples run as written: every ```python block, in order, in one
namespace, from the source tree (they load the shipped robots and scenarios by path)."""

import os
import re
from pathlib import Path

ROOT = Path(os.environ.get("CTRFORCE_SOURCE_DIR", Path(__file__).resolve().parents[2]))


def test_readme_python_examples_run(monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert len(blocks) >= 3
    monkeypatch.chdir(ROOT)
    namespace = {}
    for k, block in enumerate(blocks):
        exec(compile(block, f"README.md python block {k + 1}", "exec"), namespace)
    assert namespace["out"]["forces"].shape == (50, 3)
    assert str(namespace["e"].status) == "SampleStatus.Ok"
