#!/usr/bin/env bash
# Lint, build everything and run all tests through ctest: C++ GoogleTest, pytest, the CMake
# package consumer, the wheel check (build, manylinux repair, install into a fresh venv, run)
# and the sanitizer job (C++ tests and the CLI corpus under ASan + UBSan).
#   bash scripts/test.sh
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/scripts/deps.sh"
build="$root/build/test"
bash "$root/scripts/lint.sh"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCTRFORCE_BUILD_TESTS=ON -DCTRFORCE_BUILD_BENCHMARKS=ON \
  -DCTRFORCE_TEST_WHEEL=ON -DCTRFORCE_TEST_SANITIZERS=ON \
  -DPython_EXECUTABLE="$VENV_PY" -Dpybind11_DIR="$("$VENV_PY" -m pybind11 --cmakedir)" >/dev/null
cmake --build "$build" -j "$(nproc)"
cd "$build"
ctest --output-on-failure -j "$(nproc)"
