#!/usr/bin/env bash
# The aiming study (issue #34, results/encoders.md), in resumable cells: each cell trains one
# run with `mgu train` (resumes its training_state), keeps its final checkpoint, scores it on
# the tuning seeds (`mgu eval --seed-range tuning`, never the evaluation seeds), probes it
# (`research.sensitivity`: object and arm gain; `research.perception`: the layout at every
# stage) and copies its small results to results/encoders/<cell>/, to be committed.
# A finished cell is skipped; rerun the script to resume. The plan and the rule that picks the
# winner are written in results/encoders.md before the cells run. Usage:
#   scripts/encoders_study.sh [CELL ...]      # default: every cell below, in order
# Needs data/noisy_corr (`mgu demos --per-task 36 --noise 0.03 --noise-corr 8 --out data/noisy_corr`).
set -euo pipefail
# One { } block: bash reads it whole before running it, so an edit changes the next run only.
{
cd "$(dirname "$0")/.."
mgu=.venv/bin/mgu
# One thread: the other core stays free for the scoring, probes and the rest of the session's
# work; the minutes reported are those of this one-thread training (results/encoders.md).
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
EPOCHS=${EPOCHS:-150}
ROLLOUTS=${ROLLOUTS:-20}  # tuning rollouts per task
ROOT=${ROOT:-runs/encoders}
RESULTS=${RESULTS:-results/encoders}
# The recipe every cell shares (results/recipe.md): warm-up + cosine, the final checkpoint.
COMMON=(--epochs "$EPOCHS" --keep final --selection-rollouts 2 --eval-every 25)
declare -A CELLS=(  # name -> "dataset|variant|extra mgu train arguments"
  # every lever at once: keypoints, deterministic latents, the privileged layout read-out on h_t
  [kp_det_layout]="data/noisy_corr|proposed|--set encoder=keypoints --set sample_latents=false --set layout_weight=1000"
  # one lever each, against the recipe cell results/recipe/proposed_corrnoise (53/100)
  [det]="data/noisy_corr|proposed|--set sample_latents=false"
  [kp_det]="data/noisy_corr|proposed|--set encoder=keypoints --set sample_latents=false"
  [det_layout]="data/noisy_corr|proposed|--set sample_latents=false --set layout_weight=1000"
  [kp]="data/noisy_corr|proposed|--set encoder=keypoints"
  # added 14:35, before they ran (results/encoders.md, "Cells added"): against det
  [det_steps]="data/noisy_corr|proposed|--set sample_latents=false --set step_weighting=per_step"
  [det_pre]="data/noisy_corr|proposed|--set sample_latents=false --set pretrain_steps=1500"
  [det_window]="data/noisy_corr|proposed|--set sample_latents=false --set train_window=20 --epochs 300"
  # data/kitchen = `mgu demos --per-task 36 --out data/kitchen` (the expert's clean demonstrations)
  [det_clean]="data/kitchen|proposed|--set sample_latents=false"
  # added 14:58 after kp_det_layout's 38/100 (arm gain 1.5 on the lid B tasks: it continues its own
  # arm), before they ran: one lever each on the recipe, sampled latents kept; against recipe 53
  [steps]="data/noisy_corr|proposed|--set step_weighting=per_step"
  [pre]="data/noisy_corr|proposed|--set pretrain_steps=1500"
  # added 15:09, before it ran: the steps a continued motion misses count most (against copycat)
  [keyframe]="data/noisy_corr|proposed|--set step_weighting=keyframe"
  # added 15:26 after det's 62/100 (the best so far), before they ran: det with each other lever
  [det_keyframe]="data/noisy_corr|proposed|--set sample_latents=false --set step_weighting=keyframe"
  # added 15:36 after det's read-outs (h_t holds the object to 0.32 cm, its command to 0.81): the
  # head reads the layout read-out too (privileged labels in training)
  [det_layout_head]="data/noisy_corr|proposed|--set sample_latents=false --set layout_weight=1000 --set layout_to_head=true"
  # added 17:00 (second session), before it ran: 4x the layouts at det's steps (35 epochs of 700
  # episodes = 1,225 steps); data/noisy_corr144 = the recipe's demos command with --per-task 144
  [det_data4]="data/noisy_corr144|proposed|--set sample_latents=false --epochs 35"
  # added 17:00, before it ran: no training; det's head refitted by ridge (research.head_refit)
  [det_refit]="data/noisy_corr|refit:runs/encoders/det|"
  # added 17:29, before it ran: det_window at 4,800 steps (if det_window's steps are cheap enough)
  [det_window4]="data/noisy_corr|proposed|--set sample_latents=false --set train_window=20 --epochs 600"
  # added 18:06, before it ran: det at twice the steps (whole sequences)
  [det_long]="data/noisy_corr|proposed|--set sample_latents=false --epochs 300"
  # added in the third session, before they ran: the heads predict the residual to the task's
  # mean action at each step (the policy's own step clock), alone and with windows
  [det_mean]="data/noisy_corr|proposed|--set sample_latents=false --set action_baseline=task_step_mean"
  [det_mean_window]="data/noisy_corr|proposed|--set sample_latents=false --set action_baseline=task_step_mean --set train_window=20 --epochs 300"
  # added in the third session, before they ran: det's image epochs, then ten times the steps on the
  # frozen encoders' cached features (mgu_policy/training/cached_features.py)
  [det_frozen]="data/noisy_corr|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --epochs 1800 --eval-every 300"
  [det_frozen144]="data/noisy_corr144|proposed|--set sample_latents=false --set frozen_encoder_epoch=35 --epochs 475 --eval-every 100"
  # added while det_frozen trained, before its tuning score: the same within the 45-minute budget
  [det_frozen600]="data/noisy_corr|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --epochs 600 --eval-every 150"
  # added in the fourth session, before they ran: det_frozen and det_frozen144 with the recurrence
  # of the cached-feature phase compiled (torch.compile; run each after emptying torch's disk cache)
  [det_frozen_fast]="data/noisy_corr|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --epochs 1800 --eval-every 300"
  [det_frozen144_fast]="data/noisy_corr144|proposed|--set sample_latents=false --set frozen_encoder_epoch=35 --set compile_recurrence=true --epochs 475 --eval-every 100"
  # added in the fifth session, before they ran: det_frozen_fast with the frozen features made to
  # hold the ball: perception pre-training (privileged labels), or a shift in place of the trimming
  # crop; scored on 40 tuning seeds per task (ROLLOUTS=40), against det_frozen_fast on the same 200
  [det_frozen_pre]="data/noisy_corr|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --epochs 1800 --eval-every 300"
  # added 03:18, before it ran: the same options on mgu_only (no KL alignment)
  [det_frozen_nokl]="data/noisy_corr|mgu_only|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --epochs 1800 --eval-every 300"
  [det_frozen_shift]="data/noisy_corr|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set crop_max_px=0 --set shift_max_px=3 --epochs 1800 --eval-every 300"
  # added in the sixth session (05:53), before they ran: det_frozen_fast against memorising its
  # 160 training episodes (training action loss 0.0011, validation 0.0087): ten times the weight
  # decay, or four times the augmented copies of every frame in the feature cache
  [det_frozen_wd]="data/noisy_corr|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set weight_decay=0.1 --epochs 1800 --eval-every 300"
  # added 06:46, before it ran: the same on copies with the props the task never needs drawn moved
  # (mgu rerender --props-cm 2.5; data/noisy_corr_props, see results/encoders.md), at the same steps
  [det_frozen_props]="data/noisy_corr_props|proposed|--set sample_latents=false --set frozen_encoder_epoch=38 --set compile_recurrence=true --epochs 451 --eval-every 150"
  [det_frozen_copies]="data/noisy_corr|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set feature_copies=32 --epochs 1800 --eval-every 300"
  # added in the seventh session, before it ran: det_frozen_fast on demonstrations recorded on
  # layouts 1.6x as wide (`mgu demos --out data/noisy_corr_wide --noise 0.03 --noise-corr 8
  # --layout-spread 1.6`, 36 per task); tuning rollouts on the benchmark's layouts
  [det_frozen_wide]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --epochs 1800 --eval-every 300"
  # added in the eighth session, before they ran: det_frozen_wide with the keypoint encoder (a
  # spatial soft-argmax that can peak on a 1-2 px ball), and with perception supervision
  # (privileged: pre-training on rendered wide layouts and a layout read-out on every view's latent)
  [kp_det_frozen_wide]="data/noisy_corr_wide|proposed|--set encoder=keypoints --set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --epochs 1800 --eval-every 300"
  [det_frozen_wide_pre_views]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=1000 --set layout_stage=views --epochs 1800 --eval-every 300"
  # added in the ninth session (16:09), before it ran: det_frozen_wide without the trim-and-resize
  # crop, whose zoom moves the ball (~16 px from the top view's centre) by up to ~2 px, its whole layout spread
  [det_frozen_wide_nocrop]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set crop_max_px=0 --epochs 1800 --eval-every 300"
  # added 16:30, after det_frozen_wide_pre_views (the ball found, lid_closing's pan lost), before
  # it ran: the same with a tenth of the layout read-out's weight, so that it crowds the latents less
  [det_frozen_wide_pre_views100]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=100 --set layout_stage=views --epochs 1800 --eval-every 300"
  # added 17:26, after det_frozen_wide_nocrop, before det_frozen_wide_pre_views100 scored: both ball levers
  [det_frozen_wide_pre_views100_nocrop]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=100 --set layout_stage=views --set crop_max_px=0 --epochs 1800 --eval-every 300"
  # added 18:29 (tenth session), before they ran: det_frozen_wide at 1.5x the image size (data:
  # `mgu demos --out data/noisy_corr_wide_x1.5 --per-task 36 --noise 0.03 --noise-corr 8
  # --layout-spread 1.6 --image-scale 1.5`), a second training seed of it (the spread only), and
  # det_frozen_wide_pre_views with latents twice as wide
  [det_frozen_wide_x15]="data/noisy_corr_wide_x1.5|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --epochs 1800 --eval-every 300"
  [det_frozen_wide_s1]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --epochs 1800 --eval-every 300 --seed 1"
  [det_frozen_wide_pre_views_lat32]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=1000 --set layout_stage=views --set latent_dim=32 --epochs 1800 --eval-every 300"
  # added 18:41, after det_frozen_wide_pre_views100_nocrop (the gate's mix loses what the top view's
  # latent holds), before it ran: one layout read-out shared by every view's latent mean
  [det_frozen_wide_pre_shared]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=1000 --set layout_stage=views_shared --epochs 1800 --eval-every 300"
  # added 20:07, after det_frozen_wide_pre_shared (the layout kept, the action fitted worse), before it ran
  [det_frozen_wide_pre_shared300]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=300 --set layout_stage=views_shared --epochs 1800 --eval-every 300"
  # added 21:40 (eleventh session), before it ran: the open-loop reference's per-step map of the
  # layout as the heads' baseline, fed by a read-out of h_t (privileged labels)
  [det_frozen_wide_pre_prior]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=1000 --set layout_stage=views_shared --set action_baseline=task_step_layout --epochs 1800 --eval-every 300"
  # added 22:10, before it ran: the wide data with re-grasp demonstrations (not privileged)
  [det_frozen_wide_miss]="data/noisy_corr_wide_miss0.5|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --epochs 1800 --eval-every 300"
  # added 22:25, before it ran: keyframe weighting of the action loss on the wide data (not privileged)
  [det_frozen_wide_keyframe]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set step_weighting=keyframe --epochs 1800 --eval-every 300"
  # added 22:39, before it ran: the layout labels on the first 20 steps only (aim and grasp, not the place)
  [det_frozen_wide_pre_shared_early]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=1000 --set layout_stage=views_shared --set layout_steps=20 --epochs 1800 --eval-every 300"
  # added 00:50 (twelfth session), before they ran: the layout term on each task's own object and goal only
  [det_frozen_wide_pre_views_own]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=1000 --set layout_stage=views --set layout_columns=task_own --epochs 1800 --eval-every 300"
  [det_frozen_wide_pre_shared_own]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=1000 --set layout_stage=views_shared --set layout_columns=task_own --epochs 1800 --eval-every 300"
  # added 01:25, before it ran: an exponential moving average of the weights (not privileged)
  [det_frozen_wide_ema]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set ema_decay=0.999 --epochs 1800 --eval-every 300"
  # added 01:46, before it ran: the own columns read from the fused latent
  [det_frozen_wide_pre_fused_own]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set pretrain_steps=1500 --set layout_weight=1000 --set layout_stage=fused --set layout_columns=task_own --epochs 1800 --eval-every 300"
  # added 14:17 (eighteenth session), before it ran: the winner with its recurrent state forgotten
  # at random training steps (the ball's close comes by the clock: results/table1_aim.md, 14:14)
  [det_frozen_wide_ema_reset]="data/noisy_corr_wide|proposed|--set sample_latents=false --set frozen_encoder_epoch=150 --set compile_recurrence=true --set ema_decay=0.999 --set hidden_reset_prob=0.05 --epochs 1800 --eval-every 300"
)
ORDER=(kp_det_layout det kp_det det_layout kp det_steps det_pre det_window det_clean steps pre keyframe det_keyframe det_layout_head det_data4 det_refit det_window4 det_long det_mean det_mean_window det_frozen det_frozen144 det_frozen600 det_frozen_fast det_frozen144_fast det_frozen_pre det_frozen_shift det_frozen_nokl det_frozen_wd det_frozen_props det_frozen_copies det_frozen_wide kp_det_frozen_wide det_frozen_wide_pre_views det_frozen_wide_nocrop det_frozen_wide_pre_views100 det_frozen_wide_pre_views100_nocrop det_frozen_wide_x15 det_frozen_wide_pre_shared det_frozen_wide_pre_views_lat32 det_frozen_wide_pre_shared300 det_frozen_wide_s1 det_frozen_wide_pre_prior det_frozen_wide_miss det_frozen_wide_pre_shared_early det_frozen_wide_keyframe det_frozen_wide_pre_views_own det_frozen_wide_pre_shared_own det_frozen_wide_ema det_frozen_wide_pre_fused_own det_frozen_wide_ema_reset)
for cell in "${@:-${ORDER[@]}}"; do
  spec=${CELLS[$cell]:?"unknown cell $cell; cells: ${ORDER[*]}"}
  IFS='|' read -r data variant extra <<<"$spec"
  run=$ROOT/$cell
  if [ -f "$RESULTS/$cell/tuning.json" ]; then echo "cell $cell: done (in $RESULTS/$cell)"; continue; fi
  if [[ $variant == refit:* ]]; then  # a trained cell's head refitted by ridge, no training
    echo "cell $cell: refitting ${variant#refit:}'s head on $data ($(date -u +%H:%M))"
    [ -d "$run" ] || .venv/bin/python -m research.head_refit "${variant#refit:}" --data "$data" --out "$run"
  else
    echo "cell $cell: training $variant on $data ($(date -u +%H:%M))"
    eval "$mgu train --data $data --variant $variant --out $run ${COMMON[*]} $extra"
  fi
  echo "cell $cell: scoring on the tuning seeds ($(date -u +%H:%M))"
  $mgu eval --run "$run" --seed-range tuning --rollouts "$ROLLOUTS" --workers 2 --out "$run/tuning.json"
  .venv/bin/python -m research.sensitivity "$run" --seeds 4 --out "$run/sensitivity" > /dev/null
  if .venv/bin/python -c "import research.perception" 2>/dev/null; then
    .venv/bin/python -m research.perception "$run" --place --out "$run/perception" > /dev/null
  fi
  mkdir -p "$RESULTS/$cell.tmp"
  cp "$run"/{summary.json,metrics.jsonl,config.json,train_command.json,tuning.json,tuning_config.json} \
     "$run"/sensitivity.{json,md} "$RESULTS/$cell.tmp/"
  cp "$run"/perception.{json,md} "$run"/refit.json "$RESULTS/$cell.tmp/" 2>/dev/null || true
  # a re-rendered dataset's record (its factors), so that the report can label sim re-rendering
  .venv/bin/python -c 'import json, sys
r = json.load(open(sys.argv[1])).get("rerender")
if r: json.dump(r, open(sys.argv[2], "w"), indent=1)' "$data/manifest.json" "$RESULTS/$cell.tmp/data_rerender.json"
  # what it trained on (demonstrations per task: the report lets only the paper's 36 win)
  .venv/bin/python -c 'import json, sys; from pathlib import Path; from research.encoders_report import dataset_record
json.dump(dataset_record(Path(sys.argv[1])), open(sys.argv[2], "w"), indent=1)' "$data" "$RESULTS/$cell.tmp/dataset.json"
  rm -rf "${RESULTS:?}/$cell" && mv "$RESULTS/$cell.tmp" "$RESULTS/$cell"
  echo "cell $cell: finished ($(date -u +%H:%M))"
done
exit
}
