#!/usr/bin/env bash
# Quick-start command 2: lint, type-check and run the whole test suite.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prelude.sh"
"$venv/bin/ruff" check uvm_correction test bench
"$venv/bin/mypy" uvm_correction test bench
# Two workers: the tests that start DDS or processes run one after the other on one of them
# (test/conftest.py, SERIAL_GROUP), the plain-core tests on both.
"$venv/bin/python" -m pytest -n "${UVM_TEST_WORKERS:-2}" --dist loadgroup "$@"
