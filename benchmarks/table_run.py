"""The orchestration behind `mgu table`: train every row (K seeds), evaluate, write the table."""

from __future__ import annotations

import time
from pathlib import Path

from benchmarks.perf_env import machine
from benchmarks.rollout import evaluate
from benchmarks.stats import summarise
from benchmarks.table import row_summary, train_row, write_table
from kitchen_sim import constants as C
from kitchen_sim.lock import folder_lock


def run_dir(runs: Path, variant: str, seed: int) -> Path:
    return Path(runs) / f"{variant}_seed{seed}"


def run_table(args, command: str) -> int:
    with folder_lock(args.runs, f"mgu table --runs {args.runs}"):
        return _run_table(args, command)


def _run_table(args, command: str) -> int:
    started = time.perf_counter()
    rows, timings = {}, {}
    for variant in args.variants:
        per_seed = []
        for seed in range(args.train_seeds):
            run = run_dir(args.runs, variant, seed)
            t = time.perf_counter()
            epochs = args.act_epochs or args.epochs if variant == "act" else args.epochs
            train_row(args.data, variant, run, epochs, seed, args.device, args.selection_rollouts,
                      args.eval_every)
            t_train = time.perf_counter() - t
            t = time.perf_counter()
            results = evaluate(f"run:{run}", C.TASK_NAMES, args.rollouts, workers=args.workers, cache=args.cache)
            timings[f"{variant}_seed{seed}"] = {"train_s": round(t_train), "eval_s": round(time.perf_counter() - t)}
            per_seed.append(summarise(results))
        rows[variant] = row_summary(per_seed)
        meta = {"rollouts_per_task": args.rollouts, "train_seeds": args.train_seeds,
                "epochs": args.epochs or "variant default",
                "act_epochs": args.act_epochs or args.epochs or "variant default",
                "machine": machine().get("cpu_model", "?"),
                "wall_clock_s": round(time.perf_counter() - started), "timings_s": timings}
        write_table(rows, Path(args.out), command, meta)  # after every row: partial results survive
    print(Path(args.out).with_suffix(".md").read_text())
    return 0
