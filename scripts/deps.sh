#!/usr/bin/env bash
# Install what ctrforce needs on Debian/Ubuntu, idempotently and non-interactively, then make
# the project's Python environment (.venv). Sourced by setup.sh and test.sh.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

debs=(libeigen3-dev libsundials-dev libopenblas-serial-dev libcli11-dev libtomlplusplus-dev libgtest-dev libbenchmark-dev
      clang-format g++ make pkg-config python3-dev python3-venv)
missing=()
for p in "${debs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
command -v cmake >/dev/null 2>&1 || missing+=(cmake)
if [ ${#missing[@]} -gt 0 ]; then
  echo "ctrforce: installing Debian packages: ${missing[*]}" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

PY="${PYTHON:-python3}"
if [ ! -x "$root/.venv/bin/python" ]; then
  "$PY" -m venv "$root/.venv"
fi
VENV_PY="$root/.venv/bin/python"
if ! { "$VENV_PY" -c "import numpy, pytest, scipy, pybind11, scikit_build_core, matplotlib, ruff, pybind11_stubgen, auditwheel, pyigtl, rerun, dask, distributed, pyarrow, tqdm" &&
       [ -x "$root/.venv/bin/patchelf" ]; } >/dev/null 2>&1; then
  "$VENV_PY" -m pip install -q --upgrade pip
  "$VENV_PY" -m pip install -q -r "$root/scripts/requirements-dev.txt"
fi
export VENV_PY
