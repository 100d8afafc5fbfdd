#!/usr/bin/env bash
# ACT's tuning sweep (issue #5): chunk size and model size, each trained EPOCHS epochs with
# closed-loop checkpoint selection, then scored on the tuning seeds (`mgu eval --seed-range tuning`), never the
# evaluation seeds. Writes runs/tune_act/<config>/ and results/act_tuning.{md,json}.
# Needs data/kitchen (`mgu demos --out data/kitchen`). About 7 min per config on 2 cores.
set -euo pipefail
# The whole script is one { } block: bash reads it to the end before running it, so an edit of
# this file while it runs changes the next run only, never the running one.
{
cd "$(dirname "$0")/.."
mgu=.venv/bin/mgu
EPOCHS=${EPOCHS:-100}
ROLLOUTS=${ROLLOUTS:-6}  # tuning rollouts per task
ROOT=${ROOT:-runs/tune_act}
CONFIGS=(  # name|mgu train overrides
  "k15_d128|"
  "k5_d128|--set chunk_size=5"
  "k30_d128|--set chunk_size=30"
  "k15_d256|--set dim_model=256 --set dim_feedforward=1024"
)
for entry in "${CONFIGS[@]}"; do
  name=${entry%%|*}
  # shellcheck disable=SC2086  # the overrides are separate words on purpose
  $mgu train --data data/kitchen --variant act --out "$ROOT/$name" --epochs "$EPOCHS" ${entry#*|}
  $mgu eval --run "$ROOT/$name" --seed-range tuning --rollouts "$ROLLOUTS" --workers 2 \
      --out "$ROOT/$name/tuning.json"
done
.venv/bin/python -m research.tuning "$ROOT" --out results/act_tuning \
    --title "ACT tuning sweep ($EPOCHS epochs each, $ROLLOUTS tuning rollouts per task)"
exit
}
