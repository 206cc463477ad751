#!/usr/bin/env bash
# The sanitizer job: build the C++ tests and the CLI with AddressSanitizer + UBSan
# (float-cast-overflow included, every report fatal, Eigen's bounds asserts on), run the C++
# tests and the malformed-input corpus against the sanitized CLI. Run by `scripts/test.sh --full`.
#   bash scripts/sanitize.sh [build-dir]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build/sanitize}"
py="${VENV_PY:-$root/.venv/bin/python}"
# -O1 keeps the compile affordable on small machines; no NDEBUG, so eigen_assert checks indices.
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release "-DCMAKE_CXX_FLAGS_RELEASE=-O1" -DCTRFORCE_SANITIZE=ON \
  -DCTRFORCE_BUILD_TESTS=ON -DCTRFORCE_BUILD_PYTHON=OFF -DCTRFORCE_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" -j "$(nproc)" --target ctrforce_cli ctrforce_tests
# exitcode 86: a sanitizer report is told apart from a clean error exit (the corpus checks it).
export ASAN_OPTIONS="halt_on_error=1:exitcode=86:detect_leaks=1:strict_string_checks=1:check_initialization_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# The C++ tests in four GoogleTest shards per core, run one per core at a time: shards are
# dealt round-robin, so small ones even out the long tests (two shards left a core idle for a
# minute). Each shard's report is kept.
shards=$((4 * $(nproc)))
run_shard() {
  GTEST_TOTAL_SHARDS="$2" GTEST_SHARD_INDEX="$1" "$3/ctrforce_tests" --gtest_brief=1 >"$3/shard_$1.log" 2>&1
}
export -f run_shard
failed=0
seq 0 $((shards - 1)) | xargs -P "$(nproc)" -I{} bash -c 'run_shard "$@"' _ {} "$shards" "$build" || failed=1
for ((i = 0; i < shards; ++i)); do
  cat "$build/shard_$i.log"
done
[ "$failed" -eq 0 ] || { echo "sanitize: C++ tests failed under the sanitizers" >&2; exit 1; }
CTRFORCE_CLI="$build/ctrforce" CTRFORCE_SOURCE_DIR="$root" \
  "$py" -m pytest -q -p no:cacheprovider "$root/tests/python/test_corpus.py"
echo "sanitize: C++ tests and the CLI corpus ran clean under ASan + UBSan"
