#!/usr/bin/env bash
# The wheel a user gets: build it from the source folder, repair it to a manylinux tag, check
# that the extension and the bundled CLI need nothing outside the wheel but the C/C++ runtime,
# install it into a fresh venv (no Debian build dependency used) and run `ctrforce demo`,
# `import ctrforce` and an estimate there.
# Run by `scripts/test.sh --full`.
#   bash scripts/wheel_check.sh [work-dir]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="${VENV_PY:-$root/.venv/bin/python}"
bin="$(dirname "$py")"
export PATH="$bin:$PATH"  # auditwheel runs patchelf (both from scripts/requirements-dev.txt)
work="${1:-$(mktemp -d)}"
rm -rf "$work" && mkdir -p "$work"
fail() { echo "wheel_check: $*" >&2; exit 1; }

# The build tree: build/wheel, made anew (a clean build), at the depth of build/test and of
# setup.sh's build/pip, so that ccache serves their objects (scripts/deps.sh). Nothing else may be
# written into the source folder (stubs, staged files).
listing() { ls -A "$root" | grep -vx build; }
before="$(listing)"
rm -rf "$root/build/wheel"
# Warnings are errors, as in the Release tree: the two then compile the same objects (ccache).
CMAKE_BUILD_PARALLEL_LEVEL="${CMAKE_BUILD_PARALLEL_LEVEL:-$(nproc)}" "$py" -m pip wheel -q --no-deps --no-build-isolation \
  -Ccmake.define.CTRFORCE_WERROR=ON "-Cbuild-dir=$root/build/wheel" -w "$work/raw" "$root"
[ "$(listing)" = "$before" ] || fail "the build wrote into the source folder: $(comm -13 <(echo "$before") <(listing))"

"$bin/auditwheel" repair -w "$work/dist" "$work"/raw/*.whl >/dev/null
wheel="$(ls "$work"/dist/*.whl)"
case "$wheel" in *manylinux*) ;; *) fail "no manylinux tag: $wheel" ;; esac
"$bin/auditwheel" show "$wheel" | tr '\n' ' ' | grep -q 'consistent with the following platform tag: "manylinux_' ||
  fail "auditwheel show names no manylinux policy: $("$bin/auditwheel" show "$wheel")"

# Every ELF file in the wheel (_core and the CLI) resolves only the C/C++ runtime.
"$py" -m zipfile -e "$wheel" "$work/unpacked"
runtime='^(linux-vdso|ld-linux-x86-64|ld-linux-aarch64|libc|libm|libpthread|libdl|librt|libgcc_s|libstdc\+\+)\.so'
elves=0
while IFS= read -r -d '' f; do
  head -c 4 "$f" | grep -q $'\x7fELF' || continue
  elves=$((elves + 1))
  while read -r lib _; do
    [[ "$lib" =~ $runtime ]] || [[ "$lib" == /* ]] || fail "$(basename "$f") needs $lib: $(ldd "$f")"
  done < <(ldd "$f" | sed 's/^[[:space:]]*//')
done < <(find "$work/unpacked" -type f -print0)
[ "$elves" -ge 2 ] || fail "expected the extension and the CLI in the wheel, found $elves ELF files"
find "$work/unpacked" -path '*ctrforce/_core/__init__.pyi' | grep -q . || fail "no type stubs in the wheel"

# A fresh environment from the base interpreter, nothing but the wheel and its dependencies.
base="$("$py" -c 'import sys; print(getattr(sys, "_base_executable", sys.executable))')"
"$base" -m venv "$work/venv"
"$work/venv/bin/python" -m pip install -q "$wheel"
mkdir -p "$work/run" && cd "$work/run"
env -i PATH="$work/venv/bin:/usr/bin:/bin" HOME="$work" ctrforce demo --out-dir "$work/run/demo" >demo.txt
grep -q . demo.txt || fail "ctrforce demo printed nothing"
# The Python commands run through the venv's interpreter (the one beside the ctrforce executable).
env -i PATH="$work/venv/bin:/usr/bin:/bin" HOME="$work" ctrforce sweep --count 3 --out plan.csv \
  --robot "$("$work/venv/bin/python" -c 'import ctrforce; print(ctrforce.data_dir())')/robots/paper_table1.toml" ||
  fail "ctrforce sweep failed in the fresh venv"
[ "$(wc -l <plan.csv)" -eq 4 ] || fail "ctrforce sweep: expected a header and 3 configurations"
if "$work/venv/bin/python" -c 'import scipy' 2>/dev/null; then :; else
  env -i PATH="$work/venv/bin:/usr/bin:/bin" HOME="$work" ctrforce calibrate --robot x --log y --out z 2>err.txt &&
    fail "ctrforce calibrate without SciPy exited 0"
  grep -q "needs SciPy" err.txt || fail "ctrforce calibrate without SciPy: $(cat err.txt)"
fi
# The study specs are shipped; without the study extra the command says what to install.
spec="$("$work/venv/bin/python" -c 'import ctrforce; print(ctrforce.data_dir())')/studies/accuracy_table2.toml"
[ -f "$spec" ] || fail "the wheel ships no studies/accuracy_table2.toml"
if "$work/venv/bin/python" -c 'import pyarrow' 2>/dev/null; then :; else
  env -i PATH="$work/venv/bin:/usr/bin:/bin" HOME="$work" ctrforce study --spec "$spec" --out st 2>err.txt &&
    fail "ctrforce study without pyarrow exited 0"
  grep -q "pip install 'ctrforce\[study\]'" err.txt || fail "ctrforce study without its extra: $(cat err.txt)"
fi
env -i PATH="$work/venv/bin:/usr/bin:/bin" HOME="$work" python - <<'PY'
import pathlib

import numpy as np

import ctrforce

robot = ctrforce.load_robot(str(ctrforce.data_dir() / "robots" / "paper_table2.toml"))
q = ctrforce.Actuation([0.0, 0.0, 0.0], [0.2, 0.12, 0.06])
tip = ctrforce.shape(robot, q, ctrforce.Loads.tip([0, 0.02, 0], q)).tip
est = ctrforce.Estimator(robot, [1.0], [1.0])
e = est.update(0.0, q, tip[None, :])
assert np.all(np.isfinite(e.forces)), e
assert (pathlib.Path(ctrforce.__file__).parent / "py.typed").exists()
print("wheel_check: import, shape and estimate ok in a fresh venv:", ctrforce.__version__)
PY
echo "wheel_check: $(basename "$wheel") installs and runs in a fresh venv"
