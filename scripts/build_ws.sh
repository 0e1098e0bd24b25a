#!/usr/bin/env bash
# Builds the package with colcon into .colcon/ (the layout `ros2 run` uses on a
# Jazzy install: executables in install/uvm_correction/lib/uvm_correction).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${UVM_VENV:-$root/.venv}"
ws="${UVM_COLCON_DIR:-$root/.colcon}"
cd "$root"
"$venv/bin/colcon" --log-base "$ws/log" build --base-paths "$root" \
  --build-base "$ws/build" --install-base "$ws/install" --event-handlers console_cohesion- >/dev/null
echo "$ws/install"
