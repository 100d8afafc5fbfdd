"""Run the scripted expert on demonstration-range seeds and list every failure (for expert work).

Tune experts here, on seeds below 1,000,000 that the dataset does not use (e.g. --start 100),
never on the evaluation seeds; `mgu eval --expert` then measures the result on those.
Example: .venv/bin/python scripts/expert_probe.py lid_opening --start 100 --count 500
"""

from __future__ import annotations

import argparse
import os
from collections import Counter
from multiprocessing import get_context

import kitchen_sim  # noqa: F401  (chooses MUJOCO_GL before mujoco is imported)
from kitchen_sim import TASK_NAMES, EnvPool
from kitchen_sim.seeds import DEMO

_WORKER_ENVS: EnvPool | None = None  # a pool worker process's state, made by _init_worker


def _init_worker() -> None:
    global _WORKER_ENVS
    _WORKER_ENVS = EnvPool()


def _probe(job: tuple[str, int]) -> tuple[int, bool, str, dict]:
    from kitchen_sim.recording import record_episode

    task, seed = job
    ep = record_episode(task, seed, render=False, envs=_WORKER_ENVS)
    return seed, ep.success, ep.phases[-1], ep.stages


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", choices=TASK_NAMES)
    p.add_argument("--start", type=int, default=100, help="first index within the task's demo seeds")
    p.add_argument("--count", type=int, default=100)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    if args.start < 0 or args.count < 1 or args.start + args.count > DEMO.capacity:
        raise SystemExit(f"expert_probe: stay inside the task's demo seeds (0 <= start, start + count <= {DEMO.capacity})")
    seeds = DEMO.seeds(args.task, args.count, skip=args.start)
    os.environ.setdefault("LP_NUM_THREADS", "1")
    with get_context("spawn").Pool(args.workers, initializer=_init_worker) as pool:
        results = pool.map(_probe, [(args.task, s) for s in seeds])
    failures = [r for r in results if not r[1]]
    print(f"{args.task}: {len(results) - len(failures)}/{len(results)} succeeded on demo seeds "
          f"{seeds[0]}..{seeds[-1]}")
    for seed, _, phase, stages in failures:
        print(f"  seed {seed}: last phase {phase!r}, stages {stages}")
    print("last phase of every episode:", dict(Counter(r[2] for r in results)))


if __name__ == "__main__":
    main()
