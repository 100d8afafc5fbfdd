#!/usr/bin/env bash
# The main job on a small default: set up, check rendering, generate the demonstrations,
# train the proposed model briefly, score it on the evaluation seeds, write a results table
# and a rollout video, then score the best committed policy on the same seeds (table + video).
# About 9 minutes on 2 cores (plus the first set-up, ~1 min). Everything lands in out/quickstart/.
set -euo pipefail
# The whole script is one { } block: bash reads it to the end before running it, so an edit of
# this file while it runs changes the next run only, never the running one.
{
cd "$(dirname "$0")/.."
bash scripts/setup.sh
OUT=${OUT:-out/quickstart}
EPOCHS=${EPOCHS:-50}
mgu=.venv/bin/mgu
$mgu doctor
$mgu demos --out "$OUT/data" --per-task 36 --noise 0.03 --noise-corr 8 --workers 2  # recovery demos (results/recipe.md)
$mgu validate --data "$OUT/data"
$mgu table --data "$OUT/data" --variants proposed --epochs "$EPOCHS" --rollouts 10 \
     --runs "$OUT/runs" --cache "$OUT/rollout_cache" --out "$OUT/table1"
$mgu video --run "$OUT/runs/proposed_seed0" --task lid_opening --rollout-seed 1000000 --out "$OUT/lid_opening.mp4"
# The benchmark's best committed policy (proposed, 144 demonstrations per task, 19,200 steps) on the
# same evaluation seeds, so that the first run also shows what a competent row looks like.
BEST=results/data_scaling_16x/proposed-noisy-144-s0
$mgu eval --run "$BEST" --rollouts 10 --workers 2 --cache "$OUT/rollout_cache" --out "$OUT/best_policy.json"
$mgu video --run "$BEST" --task lid_opening --rollout-seed 1000000 --out "$OUT/best_lid_opening.mp4"
echo
echo "Smoke model ($EPOCHS epochs): $OUT/table1.md, video $OUT/lid_opening.mp4"
echo "Best committed policy:       $OUT/best_policy.md, video $OUT/best_lid_opening.mp4"
echo "The full Table I (all seven rows): .venv/bin/mgu table --data $OUT/data"
exit
}
