#!/usr/bin/env bash
# Make .venv/ at the project root and install the project into it (torch pinned to 2.13.0).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
# torch==2.13.0 is the version this project is tested with. From plain PyPI on Linux it is the
# CUDA build (runs on the CPU too, but GBs to download); set TORCH_INDEX_URL to PyTorch's CPU
# index (README, "Two commands") to take the CPU wheel instead.
if [ -n "${TORCH_INDEX_URL:-}" ]; then
  .venv/bin/python -m pip install --quiet "torch==2.13.0" --index-url "$TORCH_INDEX_URL"
else
  .venv/bin/python -m pip install --quiet "torch==2.13.0"
fi
.venv/bin/python -m pip install --quiet -e ".[dev,cluster]"
echo "set up: $(.venv/bin/python -c 'import torch, mujoco; print("torch", torch.__version__, "| mujoco", mujoco.__version__)')"
