#!/usr/bin/env bash
# Style checks run by the test command: clang-format (.clang-format) on the C++ and ruff
# (pyproject.toml [tool.ruff]) on the Python. Fix with: clang-format -i FILES; ruff format; ruff check --fix.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
mapfile -t cxx < <(git ls-files 'include/*.hpp' 'apps/*.cpp' 'apps/*.hpp' 'cpp/*.cpp' 'cpp/*.hpp' 'tests/*.cpp' 'tests/*.hpp' 'benchmarks/*.cpp' 'benchmarks/*.hpp')
clang-format --dry-run --Werror "${cxx[@]}"
"${VENV_PY:-python3}" -m ruff check python tests/python scripts
"${VENV_PY:-python3}" -m ruff format --check python tests/python scripts
echo "lint: ${#cxx[@]} C++ files and the Python package are clean"
