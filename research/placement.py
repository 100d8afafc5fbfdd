"""Where a policy puts the object down: its error from the goal against how far the goal moved.

    python -m research.placement RUN --tasks lid_closing --rollouts 20 --out RUN/placement

Closed-loop rollouts on tuning seeds (from the 1,001st of each task, as `research.sensitivity`:
not the ones `mgu eval --seed-range tuning` scores). For each episode in which the target was
lifted: the goal's planar offset from where it lies on the nominal layout (the same seed's layout
at spread 0: the objects at their nominal places), and the target's planar error from the goal at
the last step (the goal, too, where it is then). Per task and axis, the least-squares line
error = slope * offset + bias:

- slope 0: the policy puts the object where the goal is, wherever it moved;
- slope -1: it puts it where the goal lies on the nominal layout, ignoring the images.

A slope between the two is a policy that follows the goal only partly: with the goal 2 cm off
nominal, a slope of -0.3 leaves the object 0.6 cm short of it, a share of a 1.5 cm tolerance.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.dataset import atomic_write_text
from kitchen_sim.env import EnvPool
from kitchen_sim.seeds import TUNING

SEED_SKIP = 1000  # as research.sensitivity: past the tuning seeds `mgu eval` scores
MIN_OFFSET_SPREAD = 0.002  # m: below this std of the goal's offsets a slope means nothing


def nominal_goal(env, seed: int) -> np.ndarray:
    """The task's goal on the nominal layout of `seed` (the env is reset; reset it again after)."""
    env.reset(seed=seed, options={"layout_spread": 0.0})
    return env.task.goal_position(env.physics, env.layout)


def placement_episode(agent, env, seed: int) -> dict:
    """One rollout of `agent`: the goal's offset from nominal and the target's final error, in metres."""
    from benchmarks.protocol.rollout import run_rollout

    nominal = nominal_goal(env, seed)
    result = run_rollout(agent, env, seed)
    goal = env.task.goal_position(env.physics, env.layout)
    error = env.physics.pos(env.task.target) - goal
    return {"task": env.task.name, "seed": seed, "success": result["success"],
            "lifted": bool(result["stages"]["lifted"]),
            "goal_offset": np.round(goal[:2] - nominal[:2], 5).tolist(),
            "error": np.round(error[:2], 5).tolist()}


def fit(rows: list[dict]) -> dict:
    """Per axis (x, y): slope and bias (m) of error against goal offset over the lifted rows, and
    the median planar error; a slope is None where the offsets barely vary."""
    lifted = [r for r in rows if r["lifted"]]
    out = {"episodes": len(rows), "lifted": len(lifted), "successes": sum(r["success"] for r in rows)}
    if len(lifted) < 3:
        return {**out, "slope": [None, None], "bias_m": [None, None], "median_error_m": None}
    offset = np.array([r["goal_offset"] for r in lifted])
    error = np.array([r["error"] for r in lifted])
    slopes, biases = [], []
    for k in range(2):
        if offset[:, k].std() < MIN_OFFSET_SPREAD:
            slopes.append(None)
            biases.append(round(float(np.mean(error[:, k])), 4))
            continue
        slope, bias = np.polyfit(offset[:, k], error[:, k], 1)
        slopes.append(round(float(slope), 3))
        biases.append(round(float(bias), 4))
    return {**out, "slope": slopes, "bias_m": biases,
            "median_error_m": round(float(np.median(np.linalg.norm(error, axis=1))), 4)}


def probe(spec: str, tasks: list[str], rollouts: int) -> list[dict]:
    """`placement_episode` of agent `spec` (`benchmarks.protocol.agents.make_agent`) on each task's seeds."""
    from benchmarks.protocol.agents import make_agent
    from benchmarks.protocol.labels import agent_protocol

    agent, protocol = make_agent(spec), agent_protocol(spec) or 1  # a trained policy on its own layouts
    rows = []
    with EnvPool() as envs:
        for task in tasks:
            env = envs.get(task, agent.image_scale, protocol)
            for seed in TUNING.seeds(task, rollouts, skip=SEED_SKIP):
                rows.append(placement_episode(agent, env, seed))
            print(f"{task}: {rollouts} rollouts", flush=True)
    return rows


def markdown(spec: str, fits: dict[str, dict], command: str) -> str:
    def cm(v):
        return "–" if v is None else f"{100 * v:+.1f}"

    lines = [f"# Placement of `{spec}`", "", f"`{command}`", "",
             "error = slope x goal offset + bias, per axis, over the episodes that lifted the target "
             "(slope 0: follows the goal; -1: places at the nominal goal).", "",
             "| task | successes | lifted | slope x | slope y | bias x (cm) | bias y (cm) | median error (cm) |",
             "|---|---|---|---|---|---|---|---|"]
    for task, f in fits.items():
        slope = ["–" if s is None else f"{s:+.2f}" for s in f["slope"]]
        median = "–" if f["median_error_m"] is None else f"{100 * f['median_error_m']:.1f}"
        lines.append(f"| {task} | {f['successes']}/{f['episodes']} | {f['lifted']} | {slope[0]} | {slope[1]} | "
                     f"{cm(f['bias_m'][0])} | {cm(f['bias_m'][1])} | {median} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", help="a run folder (its best/ checkpoint), or `expert` for the yardstick")
    p.add_argument("--tasks", nargs="+", choices=C.TASK_NAMES, default=list(C.TASK_NAMES), metavar="TASK")
    p.add_argument("--rollouts", type=int, default=20, help="tuning-seed rollouts per task (default 20)")
    p.add_argument("--out", type=Path, required=True, help="writes OUT.json (every episode) and OUT.md")
    args = p.parse_args(argv)
    if args.rollouts < 3:
        p.error(f"--rollouts must be at least 3 to fit a line, got {args.rollouts}")
    spec = "expert" if args.run == "expert" else f"run:{args.run}"
    command = (f"python -m research.placement {args.run} --tasks {' '.join(args.tasks)} "
               f"--rollouts {args.rollouts} --out {args.out}")
    try:
        rows = probe(spec, args.tasks, args.rollouts)
    except (FileNotFoundError, ValueError) as err:  # no checkpoint there, or not a kitchen policy
        sys.exit(f"research.placement: {err}")
    fits = {task: fit([r for r in rows if r["task"] == task]) for task in args.tasks}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out.with_suffix(".json"), json.dumps({"command": command, "fits": fits, "episodes": rows},
                                                        indent=1) + "\n")
    atomic_write_text(args.out.with_suffix(".md"), markdown(spec, fits, command))
    print(args.out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()
