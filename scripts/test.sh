#!/usr/bin/env bash
# Quick-start command 2: lint, type-check and run the whole test suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/setup_venv.sh
source scripts/ros_local_env.sh
venv="${UVM_VENV:-$root/.venv}"
"$venv/bin/ruff" check uvm_correction test bench
"$venv/bin/mypy" uvm_correction
"$venv/bin/python" -m pytest "$@"
