#!/usr/bin/env bash
# Set up ctrforce on a fresh Debian machine and run the main job.
#   bash scripts/setup.sh      -> installs Debian packages + .venv, pip-installs ctrforce, runs it
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/scripts/deps.sh"
"$VENV_PY" -m pip install -q "${PIP_BUILD_FLAGS[@]}" "$(pip_build_dir pip)" "$root"  # build tree: build/pip
bin="$root/.venv/bin"
"$bin/ctrforce" demo --out-dir "$root/ctrforce-demo"
echo "ctrforce is installed in $root/.venv (activate with: source .venv/bin/activate)"
