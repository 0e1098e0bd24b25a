# Sourced (after `set -euo pipefail`) by the quick-start scripts: the repository root as the
# working directory, the venv made by scripts/setup_venv.sh and named in $venv, and DDS
# confined to this machine (scripts/ros_local_env.sh).
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/setup_venv.sh
source scripts/ros_local_env.sh
venv="${UVM_VENV:-$root/.venv}"
