#!/usr/bin/env bash
# The real-robot model of the aiming study (issue #34 item 7, results/encoders.md "The real-robot
# model"): the study's recipe trained on randomised re-renderings of the recipe's data at the same
# optimiser steps, then it and the recipe's nominal-image run scored by `mgu robustness` under the
# camera, light and colour conditions the rule reads; the randomised model's weights are kept in
# results/real_robot/$CELL/cells/ (to commit; det_frozen_fast's in results/real_robot/cells/) and exported. Steps run in order and a finished one is
# skipped; rerun to resume. Usage:
#   scripts/real_robot_model.sh [data|train|score|export ...]   # default: all four
# Needs the winner's run (runs/encoders/$CELL, `scripts/encoders_study.sh $CELL`, or another seed of
# its recipe given as NOMINAL_RUN=DIR) and its data (the `--data` of
# results/encoders/$CELL/train_command.json); the recipe's options are read from there too.
set -euo pipefail
# One { } block: bash reads it whole before running it, so an edit changes the next run only.
{
cd "$(dirname "$0")/.."
mgu=.venv/bin/mgu
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}  # one thread, as the study's cells: minutes comparable
CELL=${CELL:-det_frozen_wide_ema}            # the study's winner, trained on the nominal images
ROLLOUTS=${ROLLOUTS:-10}                      # per task per condition: 50 per condition
sub=/$CELL; [ "$CELL" != det_frozen_fast ] || sub=  # the first winner's folders predate per-cell ones
ROOT=${ROOT:-runs/real_robot$sub}
RESULTS=${RESULTS:-results/real_robot$sub}
EXPORT=runs/export/real_robot$sub
NOMINAL_RUN=${NOMINAL_RUN:-runs/encoders/$CELL}  # the recipe's run on the nominal images, scored beside
recipe=results/encoders/$CELL/train_command.json
[ -f "$recipe" ] || { echo "no finished cell $CELL: $recipe is missing" >&2; exit 2; }
NOMINAL=$(.venv/bin/python -c 'import json, sys; print(json.load(open(sys.argv[1]))["args"]["data"])' "$recipe")
RANDOMISED=${NOMINAL}_randomised
source scripts/randomisation.sh  # RERENDER: the robustness study's randomisation
# The winner's options at its optimiser steps on 4x the episodes: 38 image epochs of 32 batches
# (1,216 steps, the cell's 1,200), then 413 cached-feature epochs (13,216 steps, its 13,200).
mapfile -t RECIPE < <(.venv/bin/python -c 'import json, sys
for field in json.load(open(sys.argv[1]))["args"]["set"]:
    name = field.split("=")[0]
    print("--set"); print("frozen_encoder_epoch=38" if name == "frozen_encoder_epoch" else field)' "$recipe")
RECIPE+=(--epochs 451 --eval-every 150)
CONDITIONS=(camera_rot_1deg camera_rot_2deg camera_shift_1cm camera_shift_2cm light_30pct colours_20pct)

steps=("$@")
[ ${#steps[@]} -gt 0 ] || steps=(data train score export)
for s in "${steps[@]}"; do
  case $s in
    data)
      [ -f "$RANDOMISED/manifest.json" ] || $mgu rerender --data "$NOMINAL" --out "$RANDOMISED" "${RERENDER[@]}" ;;
    train)
      run=$ROOT/randomised/proposed_seed0
      if [ ! -f "$run/summary.json" ]; then
        echo "train: $CELL's recipe on $RANDOMISED ($(date -u +%H:%M))"
        $mgu train --data "$RANDOMISED" --variant proposed --out "$run" --keep final --selection-rollouts 2 \
            "${RECIPE[@]}"
      fi
      # the selected (final) checkpoint's weights, ~2.5 MB, kept to commit like the robustness study's
      mkdir -p "$RESULTS/cells/proposed-randomised-s0/best"
      cp "$run"/{summary.json,metrics.jsonl,config.json,train_command.json} "$RESULTS/cells/proposed-randomised-s0/"
      cp "$run"/best/* "$RESULTS/cells/proposed-randomised-s0/best/" ;;
    score)
      [ -f "$NOMINAL_RUN/summary.json" ] || {
        echo "no finished run in $NOMINAL_RUN: train it (scripts/encoders_study.sh $CELL) or name another seed's run by NOMINAL_RUN=DIR" >&2; exit 2; }
      mkdir -p "$ROOT/nominal"
      [ -e "$ROOT/nominal/proposed_seed0" ] || ln -s "$(pwd)/$NOMINAL_RUN" "$ROOT/nominal/proposed_seed0"
      for kind in nominal randomised; do
        echo "score: the model trained on $kind images ($(date -u +%H:%M))"
        $mgu robustness --runs "$ROOT/$kind" --variants proposed --conditions "${CONDITIONS[@]}" \
            --rollouts "$ROLLOUTS" --workers 2 --data "$NOMINAL" --out "$RESULTS/$kind"
      done ;;
    export)  # the exported policy (ONNX, torch-free runtime) on the nominal scene, the suite's seeds
      $mgu export --run "$ROOT/randomised/proposed_seed0" --out "$EXPORT"
      $mgu eval --exported "$EXPORT" --rollouts "$ROLLOUTS" --workers 2 \
          --out "$RESULTS/exported.json" ;;
    *) echo "unknown step $s: data, train, score or export" >&2; exit 2 ;;
  esac
done
exit
}
