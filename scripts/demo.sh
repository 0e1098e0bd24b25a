#!/usr/bin/env bash
# Quick-start command 1: the paper's scenario through the node graph.
# Builds with colcon, starts every node as its own process (as `ros2 run` does),
# records a run with and one without correction to MCAP bags, prints the
# accuracy table and writes the plots. Extra arguments go to graph_run.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prelude.sh"
install="$(bash scripts/build_ws.sh)"
# colcon's setup script puts the package's prefix on AMENT_PREFIX_PATH and PYTHONPATH.
set +u
source "$install/setup.sh"
set -u
export PATH="$venv/bin:$PATH"
exec "$venv/bin/python" -m uvm_correction.tools.graph_run "$@"
