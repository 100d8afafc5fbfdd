"""How often the expert recovers from a missed first grasp, per task: what `mgu demos --grasp-miss` can keep.

    python -m research.grasp_miss_probe --seeds 20 --out results/grasp_miss_probe.json
    python -m research.grasp_miss_probe --dataset data/noisy_corr144_miss0.5   # re-grasps in a dataset

Every episode of the first `--seeds` demo seeds of each task is recorded without images, its first
grasp pushed off the object (miss rate 1, `kitchen_sim.grasp_miss`), with and without the recovery
demos' noise. Per task and noise: successes, episodes that re-grasped, and successes that did. A
re-grasp costs ~12 of an episode's 60 steps, so a task whose nominal episode is long (the pan) can
rarely keep one. Demo seeds only: nothing here touches the tuning or evaluation seeds. With
`--dataset DIR` it counts instead, per task, the episodes of a recorded dataset whose expert
re-grasped (a `reopen` in their `expert_phases`) and those whose first grasp was pushed off.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import h5py

from kitchen_sim import constants as C
from kitchen_sim.dataset import atomic_write_bytes, read_manifest
from kitchen_sim.env import EnvPool
from kitchen_sim.recording import record_episode
from kitchen_sim.seeds import DEMO

NOISES = ((0.0, 0.0), (0.03, 8.0))  # (std rad, correlation steps): none, and the study's AR(1) noise


def probe(seeds: int, tasks: list[str]) -> list[dict]:
    """One row per (task, noise): `episodes`, `succeeded`, `regrasped`, `succeeded_after_regrasp`."""
    rows = []
    with EnvPool() as envs:
        for std, corr in NOISES:
            for task in tasks:
                row = {"task": task, "noise_std": std, "noise_corr_steps": corr, "episodes": seeds,
                       "succeeded": 0, "regrasped": 0, "succeeded_after_regrasp": 0}
                for seed in DEMO.seeds(task, seeds):
                    ep = record_episode(task, seed, render=False, envs=envs, noise_std=std,
                                        noise_corr_steps=corr, grasp_miss_rate=1.0)
                    regrasped = "reopen" in ep.phases
                    row["succeeded"] += ep.success
                    row["regrasped"] += regrasped
                    row["succeeded_after_regrasp"] += ep.success and regrasped
                rows.append(row)
                print(json.dumps(row), flush=True)
    return rows


def dataset_regrasps(root: Path) -> dict[str, dict]:
    """Per task of the dataset at `root`: `episodes`, `regrasped` and `pushed_off` (a miss offset)."""
    counts: dict[str, dict] = {}
    for entry in read_manifest(root)["episodes"]:
        with h5py.File(Path(root) / entry["file"], "r") as f:
            phases = json.loads(f.attrs["expert_phases"])
            offset = json.loads(f.attrs.get("grasp_miss_offset", "null"))
        c = counts.setdefault(entry["task"], {"episodes": 0, "regrasped": 0, "pushed_off": 0})
        c["episodes"] += 1
        c["regrasped"] += "reopen" in phases
        c["pushed_off"] += offset is not None
    return counts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="demo seeds per task (default 20)")
    ap.add_argument("--tasks", nargs="+", choices=C.TASK_NAMES, default=list(C.TASK_NAMES), metavar="TASK")
    ap.add_argument("--out", type=Path, help="write the rows here as JSON")
    ap.add_argument("--dataset", type=Path, metavar="DIR", help="count the re-grasps of this dataset instead")
    args = ap.parse_args(argv)
    if args.dataset:
        print(json.dumps(dataset_regrasps(args.dataset), indent=1))
        return 0
    if args.seeds < 1:
        ap.error("--seeds must be at least 1")
    rows = probe(args.seeds, args.tasks)
    if args.out:
        body = {"command": "python -m research.grasp_miss_probe " + " ".join(argv or sys.argv[1:]), "rows": rows}
        atomic_write_bytes(args.out, lambda tmp: tmp.write_text(json.dumps(body, indent=1)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
