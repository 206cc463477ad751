#!/usr/bin/env bash
# Instructions per warm Cosserat solve for several commits, in one run (callgrind counts are
# deterministic; this VM's wall clock varies 10-30 %). Builds warm_count.cpp header-only against
# each commit's include/ (git archive) with the same flags, then counts 399 warm solves.
#   bash benchmarks/versions/count.sh [COMMIT ...]      (default: e002ff8 and the work tree)
#   MATCHED=1 bash benchmarks/versions/count.sh ...     (bench_cosserat's matched-accuracy settings)
# "work" in the list means the work tree's headers.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
commits=("$@")
[ ${#commits[@]} -eq 0 ] && commits=(e002ff8 work)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
declare -A has_test
libs="-lsundials_arkode -lsundials_cvode -lsundials_nvecserial -lsundials_generic"
for c in "${commits[@]}"; do
  inc="$root/include"
  if [ "$c" != work ]; then
    mkdir -p "$tmp/$c"
    git -C "$root" archive "$c" include | tar -x -C "$tmp/$c"
    inc="$tmp/$c/include"
  fi
  extra=()
  has_test[$c]=0
  # Trees with the stability test (and the robot reader in its own header) since issue 9.
  if [ -f "$inc/ctrforce/io/robot_toml.hpp" ]; then
    extra=(-DWARM_COUNT_HAS_STABILITY -include ctrforce/io/robot_toml.hpp)
    has_test[$c]=1
  fi
  g++ -O3 -DNDEBUG -std=c++17 "${extra[@]}" -I"$inc" -I/usr/include/eigen3 \
    "$root/benchmarks/versions/warm_count.cpp" -o "$tmp/warm_$c" $libs
done
for fy in 0 0.02; do
  for s in 0 1; do
    for c in "${commits[@]}"; do
      [ "$s" = 1 ] && [ "${has_test[$c]}" = 0 ] && continue  # no stability test in that tree
      out=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "$tmp/warm_$c" "$fy" "$s" "${MATCHED:-0}" 2>&1)
      ir=$(grep -o 'Collected : [0-9]*' <<<"$out" | grep -o '[0-9]*$')
      printf '%-10s FY=%-5s stability=%s  %7.3f M instructions per warm solve  %s\n' "$c" "$fy" "$s" \
        "$(echo "$ir / 399 / 1000000" | bc -l)" "$(grep '^tip' <<<"$out")"
    done
  done
done
