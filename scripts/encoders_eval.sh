#!/usr/bin/env bash
# The aiming study's winner on the evaluation seeds (results/encoders.md, "how a winner goes to the
# evaluation seeds"): the cell's recipe trained with seeds 1 and 2 beside the cell's own run
# (seed 0), each scored on 20 evaluation seeds per task (`mgu eval`, the default seed range) and
# probed with `research.sensitivity`, and scored on the study's tuning seeds too (the cells' 40 per
# task; seed 0's are the cell's own); the small results go to results/encoders/eval/CELL-sK/, where
# `python -m research.encoders_report` reads them. A finished seed is skipped; rerun to resume.
# Usage:
#   scripts/encoders_eval.sh CELL [SEED ...]      # default seeds: 0 1 2
set -euo pipefail
# One { } block: bash reads it whole before running it, so an edit changes the next run only.
{
cd "$(dirname "$0")/.."
mgu=.venv/bin/mgu
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}  # as the cells: one thread, the minutes comparable
cell=${1:?usage: scripts/encoders_eval.sh CELL [SEED ...]}
shift
ROLLOUTS=${ROLLOUTS:-20}  # evaluation rollouts per task per seed
TUNING_ROLLOUTS=${TUNING_ROLLOUTS:-40}  # tuning rollouts per task per seed, as the cells' ROLLOUTS=40
ROOT=${ROOT:-runs/encoders}
RESULTS=${RESULTS:-results/encoders}
[ -f "$RESULTS/$cell/train_command.json" ] || { echo "no finished cell $cell in $RESULTS" >&2; exit 2; }
if [ -f "$RESULTS/$cell/refit.json" ]; then
  echo "$cell is a refitted head, not a training recipe: give the cell it was refitted from" >&2; exit 2
fi
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(0 1 2)
for seed in "${seeds[@]}"; do
  out=$RESULTS/eval/$cell-s$seed
  if [ -f "$out/eval.json" ]; then echo "$cell seed $seed: done (in $out)"; continue; fi
  if [ "$seed" = 0 ]; then
    run=$ROOT/$cell  # the cell's own run
  else
    run=$ROOT/eval/$cell-s$seed
    # the cell's training command with another seed and folder (its flags otherwise unchanged)
    command=$(.venv/bin/python -c 'import json, shlex, sys
words = shlex.split(json.load(open(sys.argv[1]))["command"])
i = words.index("--out"); words[i + 1] = sys.argv[2]
print(shlex.join(words[1:] + ["--seed", sys.argv[3]]))' "$RESULTS/$cell/train_command.json" "$run" "$seed")
    echo "$cell seed $seed: training ($(date -u +%H:%M)): mgu $command"
    eval "$mgu $command"
  fi
  echo "$cell seed $seed: scoring on the evaluation seeds ($(date -u +%H:%M))"
  $mgu eval --run "$run" --rollouts "$ROLLOUTS" --workers 2 --out "$run/eval.json"
  .venv/bin/python -m research.sensitivity "$run" --seeds 4 --out "$run/sensitivity" > /dev/null
  mkdir -p "$out.tmp"
  cp "$run"/{summary.json,config.json,train_command.json,eval.json,eval_config.json} "$run"/sensitivity.{json,md} "$out.tmp/"
  rm -rf "$out" && mv "$out.tmp" "$out"
  echo "$cell seed $seed: finished ($(date -u +%H:%M))"
done
# Every seed on the study's tuning rollouts too, for the two-seed rule's comparisons (results/encoders.md,
# 03:54, thirteenth session); seed 0's are the cell's own. Nothing is chosen from the evaluation seeds.
for seed in "${seeds[@]}"; do
  out=$RESULTS/eval/$cell-s$seed
  [ ! -f "$out/tuning.json" ] || continue
  if [ "$seed" = 0 ]; then
    cp "$RESULTS/$cell"/{tuning.json,tuning_config.json} "$out/"
  else
    run=$ROOT/eval/$cell-s$seed
    echo "$cell seed $seed: scoring on the tuning seeds ($(date -u +%H:%M))"
    $mgu eval --run "$run" --seed-range tuning --rollouts "$TUNING_ROLLOUTS" --workers 2 --out "$run/tuning.json"
    cp "$run"/{tuning.json,tuning_config.json} "$out/"
  fi
done
exit
}
