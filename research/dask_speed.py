"""Rollouts/s and training steps/s on a local Dask cluster of 1 and of 2 single-threaded workers.

    python -m research.dask_speed --run runs/recipe/mgu_only --out results/speed/dask_speed.json

Issue #12's "with N single-core workers, close to N x faster": the same work is done once on a
`LocalCluster` (127.0.0.1) of each size, timed from submission to the last result, the workers
already started. Rollouts go through `DaskEngine.evaluate` (the path of `mgu occlusion --dask`)
into a fresh cache each time, in shards of `SHARD_ROLLOUTS`; training is `--train-tasks` tasks of
`train_speed`'s synthetic optimiser steps (20 sequences x 60 steps x 3 views) at one thread each.
Run it on an otherwise idle machine: every other busy process lowers both numbers.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.perf.simulator import machine
from benchmarks.study.cluster import local_cluster
from benchmarks.study.engine import SHARD_ROLLOUTS, DaskEngine, single_threaded
from research.train_speed import timed_steps


def train_steps_task(variant: str, steps: int) -> float:
    """A Dask task: `steps` optimiser steps of `variant` at one thread; returns the seconds taken."""
    single_threaded()
    started = time.perf_counter()
    timed_steps(variant, threads=1, warmup=0, steps=steps, overrides={})
    return time.perf_counter() - started


def measure(workers: int, run: Path, tasks: list[str], rollouts: int, train_tasks: int, steps: int) -> dict:
    """Time the rollouts and the training tasks on a fresh cluster of `workers` workers."""
    with local_cluster(workers) as client, tempfile.TemporaryDirectory() as cache:
        engine = DaskEngine(client)
        started = time.perf_counter()
        engine.evaluate(f"run:{run}", tasks, rollouts, ["none"], Path(cache))
        rollout_s = time.perf_counter() - started
        started = time.perf_counter()
        futures = [client.submit(train_steps_task, "proposed", steps, pure=False) for _ in range(train_tasks)]
        client.gather(futures)
        train_s = time.perf_counter() - started
    n_rollouts, sequences = len(tasks) * rollouts, train_tasks * steps * 20
    return {"workers": workers, "rollouts": n_rollouts, "rollout_seconds": round(rollout_s, 1),
            "rollouts_per_second": round(n_rollouts / rollout_s, 3),
            "train_tasks": train_tasks, "train_seconds": round(train_s, 1),
            "sequences_per_second": round(sequences / train_s, 2)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", type=Path, required=True, help="a trained run folder (its checkpoint rolls out)")
    p.add_argument("--tasks", nargs="+", default=["lid_opening", "ball_transport"],
                   help="as many tasks as shards divide evenly between 2 workers")
    p.add_argument("--rollouts", type=int, default=2 * SHARD_ROLLOUTS, help="per task")
    p.add_argument("--train-tasks", type=int, default=2)
    p.add_argument("--steps", type=int, default=4, help="optimiser steps per training task")
    p.add_argument("--out", type=Path, default=Path("results/speed/dask_speed.json"))
    args = p.parse_args(argv)
    if not (args.run / "best").exists():
        p.error(f"{args.run} holds no trained checkpoint (no best/); train one with `mgu train`")
    rows = [measure(n, args.run, args.tasks, args.rollouts, args.train_tasks, args.steps) for n in (1, 2)]
    result = {"machine": machine(),
              "command": " ".join(["python -m research.dask_speed", *(sys.argv[1:] if argv is None else argv)]),
              "run": str(args.run), "by_workers": rows,
              "rollout_speedup": round(rows[1]["rollouts_per_second"] / rows[0]["rollouts_per_second"], 2),
              "train_speedup": round(rows[1]["sequences_per_second"] / rows[0]["sequences_per_second"], 2)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
