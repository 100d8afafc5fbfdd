#!/usr/bin/env bash
# Set up (if needed) and run the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export LP_NUM_THREADS=${LP_NUM_THREADS:-2}
.venv/bin/mgu doctor
.venv/bin/python -m pytest "$@"
