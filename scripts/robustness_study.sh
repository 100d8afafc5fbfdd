#!/usr/bin/env bash
# The visual-robustness study (issue #17 item 3), in resumable cells: each row trained on the
# nominal recovery demonstrations and on randomised re-renderings of them (`mgu rerender`), then
# every trained model scored nominally and under the visual conditions of `mgu robustness`.
# A training cell is ROW-DATA-sSEED (e.g. proposed-randomised-s0, DATA nominal or randomised); the
# step `score` scores every trained model (cached rollouts are reused), the step `export` exports
# the randomised `proposed` for the real robot (runs/export/proposed_randomised) and scores the export
# (ONNX) on the nominal scene. The plan is written in
# results/robustness.md before the runs. Usage:
#   scripts/robustness_study.sh [CELL ...]      # default: every cell of ORDER, then score
#   SHARD=0/2 scripts/robustness_study.sh       # every other training cell (and SHARD=1/2 in a
#                                               #  second shell); then run `... score` once
set -euo pipefail
# The whole script is one { } block: bash reads it to the end before running it, so an edit of
# this file while it runs changes the next run only, never the running one.
{
cd "$(dirname "$0")/.."
mgu=.venv/bin/mgu
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
STEPS=${STEPS:-1200}      # optimiser steps of every training, as the recipe
ROLLOUTS=${ROLLOUTS:-10}  # per task per condition
ROOT=${ROOT:-runs/robust}
RESULTS=${RESULTS:-results/robustness}
KL=${KL:-keep_direction}
NORM=${NORM:-global}
NOMINAL=data/noisy_corr   # `mgu demos --noise 0.03 --noise-corr 8 --out data/noisy_corr` (36 per task, the recipe's data)
RANDOMISED=data/noisy_corr_randomised
source scripts/randomisation.sh  # RERENDER: the robustness study's randomisation
declare -A ROW_ARGS=(
  [proposed]="proposed|--set kl_reading=$KL --set action_normalisation=$NORM"
  [mgu_only]="mgu_only|--set action_normalisation=$NORM"
  [act]="act|--set action_normalisation=$NORM"
)
ORDER=(proposed-nominal-s0 proposed-randomised-s0 act-nominal-s0 act-randomised-s0
       mgu_only-nominal-s0 mgu_only-randomised-s0)
if [ $# -eq 0 ] && [ -n "${SHARD:-}" ]; then
  IFS='/' read -r shard shards <<<"$SHARD"
  picked=()
  for i in "${!ORDER[@]}"; do (( i % shards == shard )) && picked+=("${ORDER[$i]}"); done
  ORDER=("${picked[@]}")
elif [ $# -eq 0 ]; then
  ORDER+=(score export)
fi

for cell in "${@:-${ORDER[@]}}"; do
  if [ "$cell" = score ]; then
    for kind in nominal randomised; do
      echo "score: models trained on $kind data ($(date -u +%H:%M))"
      $mgu robustness --runs "$ROOT/$kind" --variants proposed act mgu_only --rollouts "$ROLLOUTS" \
          --workers 2 --out "$RESULTS/$kind"
    done
    continue
  fi
  if [ "$cell" = export ]; then  # the recommended real-robot model: proposed on randomised data
    $mgu export --run "$ROOT/randomised/proposed_seed0" --out runs/export/proposed_randomised
    # the exported policy (ONNX) on the nominal scene: the same seeds as the suite's `none`
    $mgu eval --exported runs/export/proposed_randomised --rollouts "$ROLLOUTS" --workers 2 \
        --out "$RESULTS/exported_proposed_randomised.json"
    continue
  fi
  IFS='-' read -r row kind seed <<<"$cell"
  spec=${ROW_ARGS[$row]:?"unknown row in $cell; rows: ${!ROW_ARGS[*]}"}
  IFS='|' read -r variant extra <<<"$spec"
  case $kind in
    nominal) data=$NOMINAL ;;
    randomised) data=$RANDOMISED
      [ -f "$data/manifest.json" ] || $mgu rerender --data "$NOMINAL" --out "$data" "${RERENDER[@]}" ;;
    *) echo "unknown data in $cell: nominal or randomised" >&2; exit 2 ;;
  esac
  run=$ROOT/$kind/${variant}_seed${seed#s}
  if [ -f "$run/summary.json" ]; then echo "cell $cell: trained (in $run)"; continue; fi
  train=$(.venv/bin/python -c "import json, sys; print(sum(e['split'] == 'train' for e in \
      json.load(open(sys.argv[1]))['episodes']))" "$data/manifest.json")
  batches=$(( (train + 19) / 20 ))
  epochs=$(( (STEPS + batches / 2) / batches ))
  echo "cell $cell: training $variant on $data, $epochs epochs ($(date -u +%H:%M))"
  # shellcheck disable=SC2086  # the extra arguments are separate words on purpose
  $mgu train --data "$data" --variant "$variant" --out "$run" --seed "${seed#s}" --epochs "$epochs" \
      --keep final --selection-rollouts 2 --eval-every "$(( epochs / 6 > 0 ? epochs / 6 : 1 ))" \
      --set lr_schedule=cosine --set warmup_steps=50 $extra
  mkdir -p "$RESULTS/cells/$cell"
  cp "$run"/{summary.json,metrics.jsonl,config.json,train_command.json} "$RESULTS/cells/$cell/"
  if [ "$cell" = proposed-randomised-s0 ]; then  # the recommended real-robot model: its weights (~2.5 MB)
    mkdir -p "$RESULTS/cells/$cell/best" && cp "$run"/best/* "$RESULTS/cells/$cell/best/"
  fi
  echo "cell $cell: trained ($(date -u +%H:%M))"
done
exit
}
