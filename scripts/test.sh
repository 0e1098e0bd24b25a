#!/usr/bin/env bash
# Quick-start command 2: lint, type-check and run the whole test suite.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prelude.sh"
"$venv/bin/ruff" check uvm_correction test bench
"$venv/bin/mypy" uvm_correction test bench
"$venv/bin/python" -m pytest "$@"
