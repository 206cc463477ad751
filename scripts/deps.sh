#!/usr/bin/env bash
# Install what ctrforce needs on Debian/Ubuntu, idempotently and non-interactively, then make
# the project's Python environment (.venv). Sourced by setup.sh and test.sh.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

debs=(libeigen3-dev libsundials-dev libopenblas-serial-dev libcli11-dev libtomlplusplus-dev libgtest-dev libbenchmark-dev
      clang-format ccache g++ make pkg-config python3-dev python3-venv)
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
if ! { "$VENV_PY" -c "import numpy, pytest, xdist, scipy, pybind11, scikit_build_core, matplotlib, ruff, pybind11_stubgen, auditwheel, pyigtl, rerun, dask, distributed, pyarrow, tqdm, mkdocs, material, mkdocstrings_handlers.python" &&
       [ -x "$root/.venv/bin/patchelf" ]; } >/dev/null 2>&1; then
  "$VENV_PY" -m pip install -q --upgrade pip
  "$VENV_PY" -m pip install -q -r "$root/scripts/requirements-dev.txt"
fi
export VENV_PY
# Every CMake build tree of the scripts (the Release tree, the sanitizer tree, pip's wheel and
# install builds) compiles through ccache: an object one build made is not compiled again by
# another with the same flags (CMake reads the launcher from the environment).
# Paths are hashed relative to the checkout (CCACHE_BASEDIR), so build trees at the same depth
# (build/test, build/pip, build/wheel) share objects.
if [ -z "${CMAKE_CXX_COMPILER_LAUNCHER:-}" ] && command -v ccache >/dev/null 2>&1; then
  export CMAKE_CXX_COMPILER_LAUNCHER=ccache
fi
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$root}"
# One compiler name for every tree (scikit-build-core's Ninja build finds g++, a plain CMake c++):
# ccache tells compilers apart by name.
export CXX="${CXX:-g++}"
export CMAKE_BUILD_PARALLEL_LEVEL="${CMAKE_BUILD_PARALLEL_LEVEL:-$(nproc)}"
# The project's own pip builds: warnings are errors as in the Release tree (and so its objects
# are the Release tree's, for ccache), the build tools from .venv (no isolated build env).
# pip_build_dir NAME: the config setting that keeps its build tree in build/NAME, beside build/test.
PIP_BUILD_FLAGS=(--no-build-isolation -Ccmake.define.CTRFORCE_WERROR=ON)
pip_build_dir() { echo "-Cbuild-dir=$root/build/$1"; }
