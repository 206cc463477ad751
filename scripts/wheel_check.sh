#!/usr/bin/env bash
# The wheel a user gets: build it from the source folder, repair it to a manylinux tag, check
# that the extension and the bundled CLI need nothing outside the wheel but the C/C++ runtime,
# install it into a fresh venv (no Debian build dependency used) and run `ctrforce demo`,
# `import ctrforce` and an estimate there; then, with the extras, every other command once.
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

# Every command once from the installed wheel, with its extras (pip's cache from .venv serves them).
"$work/venv/bin/python" -m pip install -q "$wheel[calibrate,live,view,study]"
clean=(env -i PATH="$work/venv/bin:/usr/bin:/bin" HOME="$work" MPLBACKEND=Agg)
run() { "${clean[@]}" "$@"; }
data="$("$work/venv/bin/python" -c 'import ctrforce; print(ctrforce.data_dir())')"
robot="$data/robots/paper_table2.toml"
run ctrforce shape --robot "$robot" --alpha 0,0,0 --beta 0.2,0.12,0.06 --tip-force 0,0.02,0 --out shape.csv 2>/dev/null |
  grep -q '^tip' || fail "ctrforce shape printed no tip"
run ctrforce simulate --robot "$robot" --scenario "$data/scenarios/paper_constant_tip.toml" --out log.csv 2>/dev/null
run ctrforce estimate --robot "$robot" --log log.csv --out est.csv --shape-out shapes.csv 2>/dev/null
[ "$(wc -l <est.csv)" -eq 401 ] || fail "ctrforce estimate: expected a header and 400 rows"
run ctrforce sweep --robot "$data/robots/paper_table1.toml" --count 12 --simulate --noise-rms-3d 0.00035 --out sweep.csv 2>/dev/null
run ctrforce calibrate --robot "$data/robots/paper_table1.toml" --log sweep.csv --fit precurvature \
  --max-iterations 3 --out calibrated.toml --quiet 2>/dev/null
grep -q '^\[\[tube\]\]' calibrated.toml || fail "ctrforce calibrate wrote no robot"
run ctrforce view --log log.csv --estimates est.csv --shapes shapes.csv --save view.rrd 2>/dev/null
[ -s view.rrd ] || fail "ctrforce view wrote no recording"
# replay serves the log on a free port once live connects; live stops on Ctrl-C (exit 130)
port="$("$work/venv/bin/python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
# (started directly, not through a shell function: $! is then the command itself, which gets the signal)
"${clean[@]}" ctrforce replay --log log.csv --igtl-port "$port" --rate 0 2>replay.txt &
replay=$!
"${clean[@]}" ctrforce live --robot "$robot" --igtl "127.0.0.1:$port" --out live.csv 2>live.txt &
live=$!
for _ in $(seq 600); do [ -f live.csv ] && [ "$(wc -l <live.csv)" -ge 401 ] && break; sleep 0.1; done
kill -INT "$live"
rc=0 && wait "$live" || rc=$?
wait "$replay" || fail "ctrforce replay: $(cat replay.txt)"
[ "$rc" -eq 130 ] && [ "$(wc -l <live.csv)" -eq 401 ] || fail "ctrforce live (exit $rc): $(cat live.txt)"
cat >study.toml <<TOML
name = "wheel check"
robot = "$robot"
seed = 1
samples = 20
skip = 5
[configurations]
source = "random"
count = 1
[load]
type = "tip"
magnitude = { distribution = "uniform", low = 0.01, high = 0.02 }
direction = "lateral"
[sensors]
layouts = [[1.0]]
[noise]
levels_rms_3d = [0.0]
[[method]]
name = "iekf"
TOML
run ctrforce study --spec study.toml --out study --workers 0 --no-progress 2>/dev/null
[ -s study/runs.parquet ] || fail "ctrforce study wrote no runs.parquet"
echo "wheel_check: $(basename "$wheel") installs and runs in a fresh venv; shape, simulate, estimate, sweep," \
  "calibrate, view, replay, live and study ran from it"
