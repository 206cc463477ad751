#!/usr/bin/env bash
# Set up ctrforce on a fresh Debian machine and run the main job.
#   bash scripts/setup.sh      -> installs Debian packages + .venv, pip-installs ctrforce, runs it
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$root/scripts/deps.sh"
"$VENV_PY" -m pip install -q "$root"
bin="$root/.venv/bin"
if "$bin/ctrforce" demo --help >/dev/null 2>&1; then
  "$bin/ctrforce" demo
else
  mkdir -p "$root/ctrforce-demo"
  "$bin/ctrforce" shape --robot "$root/robots/paper_table2.toml" --alpha 0.785398,0,0 --beta 0.2,0.12,0.06 \
    --tip-force 0,0.02,0 --out "$root/ctrforce-demo/shape.csv"
fi
echo "ctrforce is installed in $root/.venv (activate with: source .venv/bin/activate)"
