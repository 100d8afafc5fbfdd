"""Which evaluation layouts a table's cells miss: per task and seed, how many cells fail it, and
whether the target's starting place explains which layouts are hard.

    python -m research.shared_misses results/table1_aim/ema/table_cells --out results/table1_aim/ema/shared_misses

Reads every ``<row>_seed<N>/rollouts.json`` under CELLS (the nominal rollouts only). For each task
it counts the cells that fail each evaluation seed. It then reads the target's starting (x, y) on
that seed's layout from the simulator (no rendering) and gives the rank correlation of the miss
counts with three coordinates: x, y, and the distance from the mean place over the task's seeds.
Each correlation comes with a two-sided permutation p (``--permutations`` draws, seeded). It is a
description: with three coordinates per task read, a p near 0.05 is no finding. Writes OUT.json and OUT.md.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from kitchen_sim.dataset import atomic_write_text
from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.protocols import episode_layout
from kitchen_sim.scene import load_model
from kitchen_sim.tasks import make_task

COORDINATES = ("x", "y", "distance from the mean place")


def miss_counts(cells: Path) -> tuple[dict[str, Counter], int]:
    """Per task: how many cells fail each seed (every scored seed a key, 0 if none fails it), and
    the number of cells read."""
    misses: dict[str, Counter] = {}
    files = sorted(cells.glob("*_seed*/rollouts.json"))
    if not files:
        raise FileNotFoundError(f"no <row>_seed<N>/rollouts.json under {cells}; give a table's cells folder")
    for file in files:
        for rollout in json.loads(file.read_text()):
            if rollout["condition"] != "none":
                continue
            task, seed = rollout["task"], int(rollout["seed"])
            misses.setdefault(task, Counter())[seed] += 0 if rollout["success"] else 1
    return misses, len(files)


def target_places(task: str, seeds: list[int], protocol: int = 1) -> np.ndarray:
    """The task's target's starting (x, y) in metres on each seed's layout, shape (len(seeds), 2)."""
    physics, target = KitchenPhysics(load_model()), make_task(task).target
    places = []
    for seed in seeds:
        physics.reset(episode_layout(protocol, seed))
        places.append(physics.pos(target)[:2].copy())
    return np.array(places)


def _ranks(values: np.ndarray) -> np.ndarray:
    """Ranks with ties averaged."""
    order = np.argsort(values, kind="stable")
    ranks = np.empty(len(values))
    ranks[order] = np.arange(len(values), dtype=float)
    for value in np.unique(values):
        tied = values == value
        ranks[tied] = ranks[tied].mean()
    return ranks


def _correlation_of_ranks(ra: np.ndarray, rb: np.ndarray) -> float:
    """Pearson's r of two rank vectors (0 when either is constant)."""
    if ra.std() == 0 or rb.std() == 0:
        return 0.0
    return float(np.corrcoef(ra, rb)[0, 1])


def rank_correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rho (0 when either side is constant)."""
    return _correlation_of_ranks(_ranks(np.asarray(a, float)), _ranks(np.asarray(b, float)))


def permutation_p(a: np.ndarray, b: np.ndarray, permutations: int, rng: np.random.Generator) -> float:
    """Two-sided p of ``rank_correlation(a, b)`` against shuffling ``b`` (ranked once: the ranks of
    a shuffled ``b`` are its ranks shuffled; 1 when either side is constant)."""
    ra, rb = _ranks(np.asarray(a, float)), _ranks(np.asarray(b, float))
    rho = abs(_correlation_of_ranks(ra, rb))
    hits = sum(abs(_correlation_of_ranks(ra, rng.permutation(rb))) >= rho - 1e-12 for _ in range(permutations))
    return (hits + 1) / (permutations + 1)


def report(cells: Path, protocol: int = 1, permutations: int = 2000, seed: int = 0) -> dict:
    """The record OUT.json holds (module docstring)."""
    misses, n_cells = miss_counts(cells)
    rng = np.random.default_rng(seed)
    tasks = {}
    for task, counts in misses.items():
        order = sorted(counts)
        m = np.array([counts[s] for s in order], float)
        places = target_places(task, order, protocol)
        values = {"x": places[:, 0], "y": places[:, 1],
                  "distance from the mean place": np.linalg.norm(places - places.mean(0), axis=1)}
        tasks[task] = {
            "misses": int(m.sum()),
            "by_seed": {str(s): int(counts[s]) for s in sorted(order, key=lambda s: (-counts[s], s))},
            "target_cm": {str(s): [round(float(v) * 100, 2) for v in p] for s, p in zip(order, places, strict=True)},
            "correlations": {name: {"rho": round(rank_correlation(v, m), 3),
                                    "p_two_sided": round(permutation_p(v, m, permutations, rng), 4)}
                             for name, v in values.items()},
        }
    return {"cells": n_cells, "protocol": protocol, "permutations": permutations, "tasks": tasks}


def markdown(record: dict, command: str) -> str:
    """OUT.md: per task, the most-missed seeds and the three correlations."""
    n = record["cells"]
    lines = [f"# Which layouts the cells miss ({n} cells)", "", f"Command: `{command}`", "",
             f"| task | misses | most missed (seed: cells failing it, of {n}) | never missed | "
             + " | ".join(f"rho, {c} (p)" for c in COORDINATES) + " |",
             "|---|---|---|---|" + "---|" * len(COORDINATES)]
    for task, t in record["tasks"].items():
        ranked = list(t["by_seed"].items())
        top = ", ".join(f"{s}: {k}" for s, k in ranked[:3])
        never = sum(1 for _, k in ranked if k == 0)
        corr = " | ".join(f"{t['correlations'][c]['rho']:+.2f} ({t['correlations'][c]['p_two_sided']:.3f})"
                          for c in COORDINATES)
        lines.append(f"| {task} | {t['misses']} | {top} | {never} seeds | {corr} |")
    lines += ["", "A description: three coordinates are read per task, so a p near 0.05 is no finding."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("cells", type=Path, help="a table's cells folder (e.g. results/table1_aim/ema/table_cells)")
    p.add_argument("--out", type=Path, required=True, help="output prefix: writes OUT.json and OUT.md")
    p.add_argument("--protocol", type=int, default=1, choices=(1, 2), help="the cells' protocol (1)")
    p.add_argument("--permutations", type=int, default=2000, help="permutation draws per correlation (2000)")
    args = p.parse_args(argv)
    try:
        record = report(args.cells, args.protocol, args.permutations)
    except FileNotFoundError as e:
        p.error(str(e))
    command = shlex.join(["python", "-m", "research.shared_misses", *(sys.argv[1:] if argv is None else argv)])
    record["command"] = command
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(Path(f"{args.out}.json"), json.dumps(record, indent=1) + "\n")
    text = markdown(record, command)
    atomic_write_text(Path(f"{args.out}.md"), text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
