#!/usr/bin/env bash
# The recipe study (issue #13), in resumable cells: each cell trains one run with `mgu train`
# (resumes its training_state), keeps its final checkpoint, scores it on the tuning seeds
# (`mgu eval --seed-range tuning`, never the evaluation seeds), probes it (`research.sensitivity`)
# and copies its small results (summary, metrics, tuning score, commands, probes) to
# results/recipe/<cell>/, to be committed.
# A finished cell is skipped; rerun the script to resume. The decision rule is written in
# results/recipe.md before the runs. Usage:
#   scripts/recipe_study.sh [CELL ...]      # default: every cell below, in order
# Needs data/noisy (`mgu demos --noise 0.02 --out data/noisy`); data/kitchen for *_clean cells,
# data/noisy_corr for the *_corrnoise cells, data/noisy_corr04 and data/noisy_corr_wide for
# proposed_corrnoise04 and proposed_wide (their lines below).
set -euo pipefail
# The whole script is one { } block: bash reads it to the end before running it, so an edit of
# this file while it runs changes the next run only, never the running one.
{
cd "$(dirname "$0")/.."
mgu=.venv/bin/mgu
# One thread per training: with two, any other busy process on a 2-core machine stalls torch's
# parallel regions (measured: 1 s per batch became 10 s while pip ran); one also matches the
# Dask workers' single thread.
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
EPOCHS=${EPOCHS:-150}
ROLLOUTS=${ROLLOUTS:-20}  # tuning rollouts per task
ROOT=${ROOT:-runs/recipe}
RESULTS=${RESULTS:-results/recipe}
# The recipe every cell shares: warm-up + cosine decay to 1 % of lr, the final checkpoint
# evaluated (selection rollouts only record the success curve).
COMMON=(--epochs "$EPOCHS" --keep final --selection-rollouts 2 --eval-every 25
        --set lr_schedule=cosine --set warmup_steps=50)
# The KL reading of the later cells: the one the rule of results/recipe.md chose from the first ones.
KL=${KL:-keep_direction}
declare -A CELLS=(  # name -> "dataset|variant|extra mgu train arguments"
  [proposed_keepdir]="data/noisy|proposed|--set kl_reading=keep_direction"
  [mgu_only]="data/noisy|mgu_only|"
  [proposed_literal]="data/noisy|proposed|--set kl_reading=literal"
  [proposed_perentry]="data/noisy|proposed|--set kl_reading=per_entry"
  [proposed_freebits]="data/noisy|proposed|--set kl_reading=free_bits"
  [proposed_bounded]="data/noisy|proposed|--set kl_reading=literal --set min_variance=0.01 --set latent_mean_bound=3"
  [proposed_keepdir_clean]="data/kitchen|proposed|--set kl_reading=keep_direction"
  [act]="data/noisy|act|"
  # later cells: normalisation, crop, ACT's literal task conditioning (results/recipe.md); raw, crop1
  # and act_concat on the AR(1) data once it was kept (compare with the *_corrnoise cells)
  [proposed_within_task]="data/noisy|proposed|--set kl_reading=$KL --set action_normalisation=within_task"
  [proposed_raw]="data/noisy_corr|proposed|--set kl_reading=$KL --set action_normalisation=raw"
  [proposed_crop1]="data/noisy_corr|proposed|--set kl_reading=$KL --set crop_max_px=1"
  [proposed_crop0]="data/noisy|proposed|--set kl_reading=$KL --set crop_max_px=0"
  [act_concat]="data/noisy_corr|act|--set task_conditioning=concat"
  # the schedule's length: twice the steps (a later --epochs wins over the common one)
  [proposed_long]="data/noisy|proposed|--set kl_reading=$KL --epochs 300"
  # recovery demos whose noise persists (AR(1), std 0.03 rad, 8 steps): data/noisy_corr =
  # `mgu demos --noise 0.03 --noise-corr 8 --out data/noisy_corr`
  [proposed_corrnoise]="data/noisy_corr|proposed|--set kl_reading=$KL"
  # the control of proposed_bounded's 57/100: the same bounded latents without any KL term
  [mgu_only_bounded]="data/noisy|mgu_only|--set min_variance=0.01 --set latent_mean_bound=3"
  # the rule's check that AR(1) recovery demos do not lower the other rows
  [mgu_only_corrnoise]="data/noisy_corr|mgu_only|"
  [act_corrnoise]="data/noisy_corr|act|"
  # stronger persisting noise (the copycat hypothesis of results/recipe.md): data/noisy_corr04 =
  # `mgu demos --noise 0.04 --noise-corr 8 --out data/noisy_corr04`
  [proposed_corrnoise04]="data/noisy_corr04|proposed|--set kl_reading=$KL"
  # wider layouts in the demonstrations (the sensitivity probe of results/recipe.md): data/noisy_corr_wide =
  # `mgu demos --noise 0.03 --noise-corr 8 --layout-spread 1.6 --out data/noisy_corr_wide`
  [proposed_wide]="data/noisy_corr_wide|proposed|--set kl_reading=$KL"
)
ORDER=(proposed_keepdir mgu_only proposed_literal proposed_perentry proposed_freebits proposed_bounded
       proposed_keepdir_clean act proposed_within_task proposed_raw proposed_crop1 proposed_crop0 act_concat
       proposed_long proposed_corrnoise mgu_only_bounded mgu_only_corrnoise act_corrnoise
       proposed_corrnoise04 proposed_wide)
for cell in "${@:-${ORDER[@]}}"; do
  spec=${CELLS[$cell]:?"unknown cell $cell; cells: ${ORDER[*]}"}
  IFS='|' read -r data variant extra <<<"$spec"
  run=$ROOT/$cell
  if [ -f "$RESULTS/$cell/tuning.json" ]; then echo "cell $cell: done (in $RESULTS/$cell)"; continue; fi
  echo "cell $cell: training $variant on $data ($(date -u +%H:%M))"
  # shellcheck disable=SC2086  # the extra arguments are separate words on purpose
  $mgu train --data "$data" --variant "$variant" --out "$run" "${COMMON[@]}" $extra
  echo "cell $cell: scoring on the tuning seeds ($(date -u +%H:%M))"
  $mgu eval --run "$run" --seed-range tuning --rollouts "$ROLLOUTS" --workers 2 --out "$run/tuning.json"
  .venv/bin/python -m research.checkpoint_diagnostics "$run" --data "$data" --out "$run/val_diagnostics.json" \
      > /dev/null
  # does it aim at the object or follow its own arm (results/recipe.md)
  .venv/bin/python -m research.sensitivity "$run" --seeds 4 --out "$run/sensitivity" > /dev/null
  mkdir -p "$RESULTS/$cell.tmp"
  cp "$run"/{summary.json,metrics.jsonl,config.json,train_command.json,tuning.json,tuning_config.json} \
     "$run"/{val_diagnostics.json,sensitivity.json,sensitivity.md} "$RESULTS/$cell.tmp/"
  rm -rf "${RESULTS:?}/$cell" && mv "$RESULTS/$cell.tmp" "$RESULTS/$cell"
  echo "cell $cell: finished ($(date -u +%H:%M))"
done
exit
}
