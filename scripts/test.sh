#!/usr/bin/env bash
# The test command, in two tiers (docs/getting-started.md, "The tests"):
#   bash scripts/test.sh          lint; the Release tree (build/test: CLI, Python module, C++
#                                 tests); through ctest every C++ test, pytest (the CLI corpus
#                                 and every code block of README.md and docs/ included) and the
#                                 CMake package consumer of the compiled core (ctrforce::ctrforce);
#                                 the docs site built with warnings as errors into site/
#   bash scripts/test.sh --full   the same, plus the benchmarks compiled, the header-only package
#                                 consumer (ctrforce::core, ctest label `full`), the sanitizer job
#                                 (scripts/sanitize.sh: the C++ tests and the CLI corpus under
#                                 ASan + UBSan) and the wheel check (scripts/wheel_check.sh: build,
#                                 manylinux repair, install into a fresh venv, every command run)
# CI (.ci/run) runs --full. Either tier ends with the time each stage took.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
full=0
case "${1:-}" in
  "") ;;
  --full) full=1 ;;
  *) echo "usage: bash scripts/test.sh [--full]" >&2; exit 2 ;;
esac

names=()
seconds=()
table() {
  local total=0
  echo "test.sh: time per stage ($([ "$full" -eq 1 ] && echo full || echo default) tier, $(nproc) cores)"
  for i in "${!names[@]}"; do
    printf '  %-12s %6d s\n' "${names[$i]}" "${seconds[$i]}"
    total=$((total + seconds[i]))
  done
  printf '  %-12s %6d s\n' total "$total"
}
record() {
  names+=("$1")
  seconds+=($(($(date +%s) - $2)))
}
# stage NAME COMMAND...: one stage in a subshell that stops at its first failing command (set -e
# holds there: the call is not a condition); on failure, the table so far and its exit status.
stage() {
  local name="$1" start rc
  shift
  start=$(date +%s)
  set +e
  (
    set -e
    "$@"
  )
  rc=$?
  set -e
  record "$name" "$start"
  if [ "$rc" -ne 0 ]; then
    table
    echo "test.sh: stage '$name' failed (exit $rc)" >&2
    exit "$rc"
  fi
}

build="$root/build/test"
build_release() {
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCTRFORCE_BUILD_TESTS=ON \
    -DCTRFORCE_BUILD_BENCHMARKS="$([ "$full" -eq 1 ] && echo ON || echo OFF)" \
    -DPython_EXECUTABLE="$VENV_PY" -Dpybind11_DIR="$("$VENV_PY" -m pybind11 --cmakedir)" >/dev/null
  cmake --build "$build" -j "$(nproc)"
}
# Tests labelled `full` (the header-only package consumer) run in the full tier only.
run_ctest() {
  cd "$build"
  rm -f "$build/pytest-summary.txt"
  if [ "$full" -eq 1 ]; then
    ctest --output-on-failure -j "$(nproc)"
  else
    ctest --output-on-failure -j "$(nproc)" -LE full
  fi
  # ctest shows pytest's output only on failure: its counts (skips included) here
  cat "$build/pytest-summary.txt"
}

# The docs site into site/ (open site/index.html): every warning an error, the API reference
# from the Release tree's module stubs, the CLI reference from its --help.
build_docs() {
  cd "$root"
  CTRFORCE_PYTHON_DIR="$build/python" CTRFORCE_CLI="$build/ctrforce" NO_MKDOCS_2_WARNING=1 \
    "$VENV_PY" -m mkdocs build --strict --quiet --site-dir "$root/site"
}

start=$(date +%s)
source "$root/scripts/deps.sh"  # Debian packages, .venv, the ccache launcher: in this shell
record deps "$start"
stage lint bash "$root/scripts/lint.sh"
stage build build_release
stage ctest run_ctest
stage docs build_docs
if [ "$full" -eq 1 ]; then
  stage sanitizers bash "$root/scripts/sanitize.sh" "$root/build/sanitize"
  stage wheel bash "$root/scripts/wheel_check.sh" "$root/build/wheel_check"
fi
table
