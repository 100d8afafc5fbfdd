#!/usr/bin/env bash
# The data-scaling study (issue #15 item 3), in resumable cells: success on the evaluation seeds
# against demonstrations per task, clean and noisy (recovery) demonstrations, one row per line.
# A cell is ROW-KIND-N-sSEED (e.g. proposed-noisy-144-s0): it makes its dataset if missing
# (`mgu demos`, resumable), trains ROW with the recipe of results/recipe.md at a fixed number of
# optimiser steps, keeps the final checkpoint, scores it on the evaluation seeds and copies its
# small results to results/data_scaling/<cell>/ (to commit). A finished cell is skipped; rerun to
# resume. The plan and the order are written in results/data_scaling.md before the runs. Usage:
#   scripts/data_scaling.sh [CELL ...]      # default: every cell of ORDER, in order
#   SHARD=0/2 scripts/data_scaling.sh        # every other cell of ORDER from the first (and
#   SHARD=1/2 scripts/data_scaling.sh        #  in a second shell the others: two side by side)
#   IMAGE_SCALE=1.5 scripts/data_scaling.sh CELL  # larger images (an option apart from Table I), in
#                                            # data/<folder>_x1.5, runs/scaling_x1.5, results/data_scaling_x1.5
#   GRASP_MISS=0.3 scripts/data_scaling.sh CELL   # demos whose first grasp misses in that share of the
#                                            # episodes (`mgu demos --grasp-miss`), in data/<folder>_miss0.3,
#                                            # runs/scaling_miss0.3, results/data_scaling_miss0.3
#   scripts/data_scaling.sh --park CELL ...  # copy an unfinished cell's training state to
#                                            # parked/<root>/CELL (to commit): a cell longer than a
#                                            # session then resumes on a fresh machine
set -euo pipefail
# The whole script is one { } block: bash reads it to the end before running it, so an edit of
# this file while it runs changes the next run only, never the running one.
{
cd "$(dirname "$0")/.."
mgu=.venv/bin/mgu
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}  # one thread per training, two cells side by side
STEPS=${STEPS:-1200}       # optimiser steps of every cell (the recipe's 150 epochs at 36 per task)
ROLLOUTS=${ROLLOUTS:-20}   # evaluation rollouts per task
NOISE=${NOISE:-0.03}       # rad, the recovery demonstrations' noise (AR(1), decided in results/recipe.md) ...
NOISE_CORR=${NOISE_CORR:-8}  # ... and its correlation time in steps (NOISE=0.02 NOISE_CORR=0: white, data/noisy)
IMAGE_SCALE=${IMAGE_SCALE:-1}  # the images' size in units of the paper's (`mgu demos --image-scale`; 1: Table I's)
case $IMAGE_SCALE in 1|1.|1.0|1.00) IMAGE_SCALE=1 ;; esac
GRASP_MISS=${GRASP_MISS:-0}  # the share of episodes whose first grasp misses (`mgu demos --grasp-miss`; 0: none)
case $GRASP_MISS in 0|0.|0.0|0.00) GRASP_MISS=0 ;; esac
scaled=""; [ "$IMAGE_SCALE" = 1 ] || scaled=_x$IMAGE_SCALE  # the suffix of a scaled cell's data and folders
[ "$GRASP_MISS" = 0 ] || scaled=${scaled}_miss$GRASP_MISS   # ... and of a missed-grasp cell's
ROOT=${ROOT:-runs/scaling$scaled}
RESULTS=${RESULTS:-results/data_scaling$scaled}
PARKED=${PARKED:-parked/$(basename "$ROOT")}  # unfinished cells' training states, committed (mgu_policy/training/parking.py)
# The recipe the study of results/recipe.md chose (KL reading, action normalisation).
KL=${KL:-keep_direction}
NORM=${NORM:-global}
declare -A ROW_ARGS=(  # row -> "variant|extra mgu train arguments"
  [proposed]="proposed|--set kl_reading=$KL --set action_normalisation=$NORM"
  [mgu_only]="mgu_only|--set action_normalisation=$NORM"
  [act]="act|--set action_normalisation=$NORM"
)
ORDER=(proposed-noisy-144-s0 act-noisy-144-s0 proposed-noisy-72-s0 act-noisy-72-s0
       proposed-noisy-36-s0 act-noisy-36-s0 proposed-clean-36-s0 proposed-clean-144-s0
       proposed-noisy-18-s0 act-noisy-18-s0 proposed-noisy-36-s1 proposed-noisy-144-s1
       act-noisy-36-s1 act-noisy-144-s1 act-clean-36-s0 act-clean-144-s0
       mgu_only-noisy-36-s0 mgu_only-noisy-144-s0 proposed-clean-72-s0 proposed-clean-18-s0)

dataset() {  # KIND N -> its folder (the recipe study's folders for the 36-per-task sets)
  local noisy=noisy
  [ "$NOISE_CORR" != 0 ] && noisy=noisy_corr
  case "$1-$2" in
    noisy-36) echo "data/$noisy$scaled" ;;
    clean-36) echo "data/kitchen$scaled" ;;
    noisy-*) echo "data/$noisy$2$scaled" ;;
    *) echo "data/$1$2$scaled" ;;
  esac
}

recipe_twin() {  # CELL -> the recipe study's cell whose training is the same command, if any
  [ -z "$scaled" ] || return 0
  case "$1" in proposed-clean-36-s0) echo proposed_keepdir_clean; return ;; esac
  local suffix
  if [ "$NOISE" = 0.03 ] && [ "$NOISE_CORR" = 8 ]; then suffix=_corrnoise
  elif [ "$NOISE" = 0.02 ] && [ "$NOISE_CORR" = 0 ]; then suffix=""
  else return 0; fi
  case "$1" in
    proposed-noisy-36-s0) echo "proposed${suffix:-_keepdir}" ;;
    act-noisy-36-s0) echo "act$suffix" ;;
    mgu_only-noisy-36-s0) echo "mgu_only$suffix" ;;
  esac
}

table_twin() {  # CELL -> the three-seed table's run of the same training (results/study.md), if any
  # at 36 per task on the study's AR(1) data `mgu table` trains ROW_seedK by the same command
  [ "$NOISE" = 0.03 ] && [ "$NOISE_CORR" = 8 ] && [ -z "$scaled" ] || return 0
  case "$1" in *-noisy-36-s*) echo "${TABLE_RUNS:-runs/table1}/${1%%-*}_seed${1##*-s}" ;; esac
}

if [ "${1:-}" = --park ]; then
  shift
  [ $# -gt 0 ] || { echo "--park needs the cells to park" >&2; exit 2; }
  for cell in "$@"; do .venv/bin/python -m mgu_policy.training.parking park "$ROOT/$cell" "$PARKED/$cell"; done
  echo "commit $PARKED; the same data_scaling.sh command resumes from it on a machine without $ROOT/<cell>"
  exit 0
fi
if [ $# -eq 0 ] && [ -n "${SHARD:-}" ]; then
  IFS='/' read -r shard shards <<<"$SHARD"
  picked=()
  for i in "${!ORDER[@]}"; do (( i % shards == shard )) && picked+=("${ORDER[$i]}"); done
  ORDER=("${picked[@]}")
fi
for cell in "${@:-${ORDER[@]}}"; do
  IFS='-' read -r row kind n seed <<<"$cell"
  spec=${ROW_ARGS[$row]:?"unknown row in $cell; rows: ${!ROW_ARGS[*]}"}
  [[ $kind == clean || $kind == noisy ]] || { echo "unknown data kind in $cell: clean or noisy" >&2; exit 2; }
  [[ $n =~ ^[0-9]+$ && $n -gt 4 && $seed =~ ^s[0-9]+$ ]] || { echo "bad cell $cell: ROW-KIND-N-sSEED" >&2; exit 2; }
  IFS='|' read -r variant extra <<<"$spec"
  data=$(dataset "$kind" "$n")
  run=$ROOT/$cell
  if [ -f "$RESULTS/$cell/eval.json" ]; then echo "cell $cell: done (in $RESULTS/$cell)"; continue; fi
  recording=(--noise 0); [ "$kind" = noisy ] && recording=(--noise "$NOISE" --noise-corr "$NOISE_CORR")
  twin=$(recipe_twin "$cell")
  if [ -n "$twin" ] && [ ! -e "$run" ] && [ -f "${RECIPE_RUNS:-runs/recipe}/$twin/summary.json" ]; then
    # the same training on the same data: copied, and `mgu train` below checks that its config is this
    # cell's (it refuses to resume a run of another config) and finds nothing left to train
    mkdir -p "$ROOT" && cp -r "${RECIPE_RUNS:-runs/recipe}/$twin" "$run"
    echo "cell $cell: training copied from the recipe study's cell $twin (the same command)"
  fi
  twin=$(table_twin "$cell")
  if [ -n "$twin" ] && [ ! -e "$run" ] && [ -f "$twin/summary.json" ]; then  # checked by `mgu train` as above
    mkdir -p "$ROOT" && cp -r "$twin" "$run" && rm -f "$run/.mgu.lock"
    echo "cell $cell: training copied from the three-seed table's run $twin (the same command)"
  fi
  if [ ! -e "$run" ] && [ -f "$PARKED/$cell/parked.json" ]; then  # parked by an earlier session
    .venv/bin/python -m mgu_policy.training.parking restore "$PARKED/$cell" "$run"
  fi
  echo "cell $cell: demonstrations $data ($(date -u +%H:%M))"
  # --wait: a second shell on the same dataset waits for the first to write it, then goes on
  [ "$IMAGE_SCALE" = 1 ] || recording+=(--image-scale "$IMAGE_SCALE")
  [ "$GRASP_MISS" = 0 ] || recording+=(--grasp-miss "$GRASP_MISS")
  $mgu demos --out "$data" --per-task "$n" "${recording[@]}" --workers 2 --wait 7200
  # The same number of optimiser steps at every size: 5 tasks x (n - 4) training episodes,
  # batches of 20 sequences.
  batches=$(( (5 * (n - 4) + 19) / 20 ))
  epochs=$(( (STEPS + batches / 2) / batches ))
  every=$(( epochs / 6 > 0 ? epochs / 6 : 1 ))
  echo "cell $cell: training $variant on $data, $epochs epochs x $batches batches ($(date -u +%H:%M))"
  # shellcheck disable=SC2086  # the extra arguments are separate words on purpose
  $mgu train --data "$data" --variant "$variant" --out "$run" --seed "${seed#s}" --epochs "$epochs" \
      --keep final --selection-rollouts 2 --eval-every "$every" \
      --set lr_schedule=cosine --set warmup_steps=50 $extra
  echo "cell $cell: scoring on the evaluation seeds ($(date -u +%H:%M))"
  $mgu eval --run "$run" --rollouts "$ROLLOUTS" --workers 2 --out "$run/eval.json"
  # does it aim at the object or follow its own arm (results/recipe.md), on tuning seeds
  .venv/bin/python -m research.sensitivity "$run" --seeds 4 --out "$run/sensitivity" > /dev/null
  # where it puts the object down against where the goal moved, on tuning seeds
  .venv/bin/python -m research.placement "$run" --rollouts 20 --out "$run/placement" > /dev/null
  mkdir -p "$RESULTS/$cell.tmp"
  cp "$run"/{summary.json,metrics.jsonl,config.json,train_command.json,eval.json,eval_config.json} \
     "$run"/{sensitivity.json,sensitivity.md,placement.json,placement.md} "$RESULTS/$cell.tmp/"
  rm -rf "${RESULTS:?}/$cell" && mv "$RESULTS/$cell.tmp" "$RESULTS/$cell"
  if [ -d "$PARKED/$cell" ]; then rm -rf "${PARKED:?}/$cell"; echo "cell $cell: its parked state removed (commit the deletion)"; fi
  echo "cell $cell: finished ($(date -u +%H:%M))"
done
exit
}
