#!/usr/bin/env bash
# The commands that produced results/ (after `mgu demos --out data/kitchen` and the `mgu table`
# command written at the top of results/table1.md). Each step reuses cached rollouts.
set -euo pipefail
# The whole script is one { } block: bash reads it to the end before running it, so an edit of
# this file while it runs changes the next run only, never the running one.
{
cd "$(dirname "$0")/.."
mgu=.venv/bin/mgu
RUNS=${RUNS:-runs/table1}
time_it() { local t=$SECONDS; "$@"; echo "[$(( SECONDS - t )) s] $*" | tee -a results/timings.log; }

for run in "$RUNS"/*_seed0; do  # each Table I run's training record (not its weights)
  mkdir -p "results/training/$(basename "$run")"
  cp "$run/metrics.jsonl" "$run/summary.json" "$run/config.json" "results/training/$(basename "$run")/"
done
time_it $mgu eval --expert --rollouts 100 --workers 2 --out results/expert_quality.json
for task in lid_opening pan_transport ball_transport lid_closing lid_transport; do
  first=$(.venv/bin/python -c "import json; eps = json.load(open('data/kitchen/manifest.json'))['episodes']; \
print(min((e for e in eps if e['task'] == '$task'), key=lambda e: e['seed'])['file'])")
  time_it $mgu video --episode "data/kitchen/$first" --out "results/videos/demo_$task.mp4"
done
time_it $mgu occlusion --runs "$RUNS" --rollouts 2 --workers 2 --out results/occlusion
# Figs. 4, 5 and the policy videos from the three-seed study's committed weights (one seed per Fig. 5 row)
CELLS=${CELLS:-results/table1_cells}
time_it $mgu plots --runs "$CELLS" --task lid_opening --rollout-seed 1000000 --out results/figures
proposed=$(.venv/bin/python -c "from benchmarks.figures.plots import trained_run; print(trained_run('$CELLS', 'proposed') or '')")
[ -n "$proposed" ] || { echo "no committed proposed weights in $CELLS (run mgu table first)" >&2; exit 2; }
for task in lid_opening pan_transport ball_transport lid_closing lid_transport; do
  seed=$(.venv/bin/python -c "from kitchen_sim.seeds import EVALUATION; print(EVALUATION.first('$task'))")
  time_it $mgu video --run "$proposed" --task "$task" --rollout-seed "$seed" \
      --out "results/videos/proposed_$task.mp4"
done
rm -rf runs/export/proposed runs/export/act
time_it $mgu export --run "$proposed" --out runs/export/proposed  # the videos' model
time_it $mgu export --run "$RUNS/act_seed0" --out runs/export/act  # ACT's weights are not committed
time_it $mgu eval --exported runs/export/proposed --rollouts 20 --workers 2 --out results/exported_proposed.json
time_it $mgu perf --what env policy demos --exported runs/export/proposed runs/export/act \
    --out results/speed/perf.json
exit
}
