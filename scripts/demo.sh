#!/usr/bin/env bash
# Quick-start command 1: the paper's scenario through the node graph.
# Builds with colcon, starts every node as its own process (as `ros2 run` does),
# records a run with and one without correction to MCAP bags, prints the
# accuracy table and writes the plots. Extra arguments go to graph_run.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/setup_venv.sh
source scripts/ros_local_env.sh
install="$(bash scripts/build_ws.sh)"
venv="${UVM_VENV:-$root/.venv}"
# colcon's setup script puts the package's prefix on AMENT_PREFIX_PATH and PYTHONPATH.
set +u
source "$install/setup.sh"
set -u
export PATH="$venv/bin:$PATH"
exec "$venv/bin/python" -m uvm_correction.graph_run "$@"
