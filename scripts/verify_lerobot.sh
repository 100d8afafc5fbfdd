#!/usr/bin/env bash
# Check `mgu convert --to lerobot` with LeRobot itself: build a LeRobot virtual environment outside
# the repository, convert DATA, load the result offline with LeRobotDataset and compare every frame
# with the HDF5 source (scripts/lerobot_check.py); the report goes to results/lerobot_check.md.
#
#   scripts/verify_lerobot.sh DATA [--video]
#
#   DATA          a dataset written by `mgu demos` (e.g. `mgu demos --out /tmp/lr_demo --per-task 2 --val-per-task 1`)
#   --video       also convert with --video and check the mp4 frames (needs FFmpeg's shared libraries)
#   LEROBOT_ENV   where the LeRobot venv goes (default: lerobot_env beside the repository); reused if there
#   OUT           where the converted datasets go (default: a new temporary folder)
#   REPORT        the report (default: results/lerobot_check.md)
#
# How the LeRobot venv is built, and why:
# - lerobot 0.4.4: the newest release for Python 3.11 (0.5 and later need 3.12) and one that reads
#   the v3.0 format (>= 0.4). It cannot share the project's venv: it pins its own torch.
# - Its pins torch<2.11 and torchvision<0.26 can only come from PyPI as multi-GB CUDA builds; this
#   machine holds torch 2.14.1 with the torchvision 0.29.1 built for it on disk (torch 2.13.0's
#   PyPI torchvision does not import). So lerobot goes in with --no-deps beside that pair, and then
#   only what `lerobot.datasets` imports, within lerobot's own bounds: datasets (with pandas and
#   pyarrow), huggingface-hub, av, packaging, jsonlines, accelerate, draccus, einops, termcolor,
#   setuptools; plus h5py to read the source files. Its other dependencies (diffusers, wandb,
#   rerun-sdk, opencv, gymnasium, pynput, pyserial, deepdiff, imageio, cmake) serve training,
#   robots and visualisation, not loading a dataset.
# - torchvision 0.29 no longer has the VideoReader behind LeRobot's "pyav" decoder, so --video
#   decodes with torchcodec 0.14 (the release built for torch 2.14), which loads FFmpeg's shared
#   libraries from the system (Debian/Ubuntu: `apt-get install ffmpeg`).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 1 ] || [ ! -f "$1/manifest.json" ]; then
  echo "usage: scripts/verify_lerobot.sh DATA [--video]  (DATA: a folder written by \`mgu demos\`)" >&2
  exit 2
fi
DATA=$1
VIDEO=${2:-}
ENV=${LEROBOT_ENV:-$(cd .. && pwd)/lerobot_env}
OUT=${OUT:-$(mktemp -d)}
REPORT=${REPORT:-results/lerobot_check.md}
PIP=("$ENV/bin/python" -m pip install --quiet)

if [ ! -x "$ENV/bin/python" ]; then
  python3.11 -m venv "$ENV"
fi
"${PIP[@]}" "torch==2.14.1" "torchvision==0.29.1"
"${PIP[@]}" --no-deps "lerobot==0.4.4"
"${PIP[@]}" "datasets>=4.0.0,<5.0.0" "huggingface-hub>=0.34.2,<0.36.0" "av>=15.0.0,<16.0.0" \
  "packaging>=24.2,<26.0" "jsonlines>=4.0.0,<5.0.0" "accelerate>=1.10.0,<2.0.0" "draccus==0.10.0" \
  "einops>=0.8.0,<0.9.0" "termcolor>=2.4.0,<4.0.0" "setuptools>=71.0.0,<81.0.0" "h5py>=3.10"

CHECK=("$DATA" "$OUT/images")
.venv/bin/mgu convert --data "$DATA" --to lerobot --out "$OUT/images"
if [ "$VIDEO" = "--video" ]; then
  if ! ldconfig -p | grep -q "libavcodec\.so"; then
    echo "--video: torchcodec needs FFmpeg's shared libraries, which this machine lacks; install them" \
         "(Debian/Ubuntu: apt-get install ffmpeg) or run without --video" >&2
    exit 2
  fi
  "${PIP[@]}" "torchcodec==0.14.0"
  .venv/bin/mgu convert --data "$DATA" --to lerobot --out "$OUT/video" --video
  CHECK+=(--video "$OUT/video")
fi
HF_HUB_OFFLINE=1 "$ENV/bin/python" scripts/lerobot_check.py "${CHECK[@]}" --out "$REPORT" \
  --command "scripts/verify_lerobot.sh $*"
