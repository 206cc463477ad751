#!/usr/bin/env bash
# Build everything and run all tests (C++ GoogleTest + pytest, both through ctest).
#   bash scripts/test.sh
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/scripts/deps.sh"
build="$root/build/test"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release \
  -DPython_EXECUTABLE="$VENV_PY" -Dpybind11_DIR="$("$VENV_PY" -m pybind11 --cmakedir)" >/dev/null
cmake --build "$build" -j "$(nproc)"
cd "$build"
ctest --output-on-failure -j "$(nproc)"
