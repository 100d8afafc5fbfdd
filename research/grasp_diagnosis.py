"""Where the arm is when the gripper closes: a trained policy against the scripted expert on the
same tuning seeds (tool-point offset from the grasp point, split into reach and aim, waist angle,
step of the close), the policy's offsets also apart for its successes and its misses."""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim import seeds

CLOSE_BELOW = (C.GRIPPER_OPEN + C.GRIPPER_CLOSED) / 2  # m: a gripper command below this closes


def reach_and_aim(offset_xy: np.ndarray, grasp_xy: np.ndarray) -> tuple[float, float]:
    """A horizontal offset split along (radial) and across (tangential, anticlockwise) the line
    from the waist axis at the origin to the grasp point."""
    along = grasp_xy / np.linalg.norm(grasp_xy)
    across = np.array([-along[1], along[0]])
    return float(offset_xy @ along), float(offset_xy @ across)


def probe_episode(agent, env, seed: int) -> dict:
    """Roll `agent` out on `env` from `seed`; the state at its first closing command.

    Returns:
        `{"task", "seed", "success", "stages", "close"}`; `close` is None if the gripper was never
        commanded shut, else the `step` and, measured as the command is given: `planar` (m, tool
        point to grasp point in the horizontal plane), its parts `radial` (m, along the line from
        the waist axis, the world origin, to the grasp point: positive beyond it, a reach error)
        and `tangential` (m, across that line, positive anticlockwise seen from above: an aim
        error of the waist), `height` (m, tool point above the grasp point), `waist` (rad,
        measured).
    """
    obs, info = env.reset(seed=seed)
    agent.begin(env)
    close = None
    for step in range(C.EPISODE_STEPS):
        action = np.asarray(agent.act(obs), dtype=np.float64)
        if close is None and action[4] < CLOSE_BELOW:
            p = env.physics
            grasp = env.task.grasp_point(p)
            offset = p.tool_pos() - grasp
            radial, tangential = reach_and_aim(offset[:2], grasp[:2])
            close = {"step": step, "planar": float(np.linalg.norm(offset[:2])), "radial": radial,
                     "tangential": tangential, "height": float(offset[2]), "waist": float(p.arm_state()[0])}
        obs, _, terminated, truncated, info = env.step(action.astype(np.float32))
        agent.after_step()
        if terminated or truncated:
            break
    return {"task": env.task.name, "seed": seed, "success": bool(info["is_success"]),
            "stages": {k: bool(v) for k, v in info["stages"].items()}, "close": close}


def compare(run: Path, tasks: list[str], rollouts: int) -> list[dict]:
    """Policy and expert episodes, paired by tuning seed: one record per (task, seed)."""
    from benchmarks.protocol.agents import ExpertAgent, make_agent
    from benchmarks.protocol.labels import agent_protocol
    from kitchen_sim.env import EnvPool

    policy, expert, envs = make_agent(f"run:{run}"), ExpertAgent(), EnvPool()
    protocol = agent_protocol(f"run:{run}")  # both on the run's own layouts
    records = []
    try:
        for task in tasks:
            for seed in seeds.TUNING.seeds(task, rollouts):
                env = envs.get(task, policy.image_scale, protocol)
                records.append({"policy": probe_episode(policy, env, seed),
                                "expert": probe_episode(expert, env, seed)})
    finally:
        envs.close()
    return records


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def close_step_slope(both: list[tuple[dict, dict]]) -> float | None:
    """The least-squares slope of the policy's close step on the expert's, over seeds where both
    closed: 1 when the policy closes later exactly where the target takes the expert longer to
    reach, 0 when it closes at the same step whatever the layout (by the clock). None with fewer
    than three seeds or when the expert always closes at one step."""
    if len(both) < 3:
        return None
    expert = np.array([e["step"] for _, e in both], dtype=float)
    policy = np.array([p["step"] for p, _ in both], dtype=float)
    spread = float(((expert - expert.mean()) ** 2).sum())
    return None if spread == 0 else float(((expert - expert.mean()) * (policy - policy.mean())).sum() / spread)


def summarise(records: list[dict]) -> dict[str, dict]:
    """Per task: how often each closed, the medians of the offsets and of the policy's difference
    from the expert (waist, step) and the close step's slope on the seeds where both closed, and
    the policy's planar offset on its successes and on its misses, the misses' also split into
    reach and aim (absolute values; every seed where the policy closed)."""
    out = {}
    for task in dict.fromkeys(r["policy"]["task"] for r in records):
        policy = [r["policy"] for r in records if r["policy"]["task"] == task]
        pairs = [(r["policy"]["close"], r["expert"]["close"]) for r in records if r["policy"]["task"] == task]
        both = [(p, e) for p, e in pairs if p and e]
        hits = [r["close"] for r in policy if r["close"] and r["success"]]
        misses = [r["close"] for r in policy if r["close"] and not r["success"]]
        out[task] = {
            "episodes": len(pairs), "policy_closed": sum(p is not None for p, _ in pairs),
            "policy_success": sum(r["success"] for r in policy),
            "policy_planar_mm": _median([1000 * p["planar"] for p, _ in both]),
            "expert_planar_mm": _median([1000 * e["planar"] for _, e in both]),
            "policy_planar_mm_success": _median([1000 * c["planar"] for c in hits]),
            "policy_planar_mm_miss": _median([1000 * c["planar"] for c in misses]),
            "policy_radial_mm_miss": _median([1000 * abs(c["radial"]) for c in misses if "radial" in c]),
            "policy_tangential_mm_miss": _median([1000 * abs(c["tangential"]) for c in misses if "tangential" in c]),
            "policy_height_mm": _median([1000 * p["height"] for p, _ in both]),
            "expert_height_mm": _median([1000 * e["height"] for _, e in both]),
            "waist_diff_mrad": _median([1000 * abs(p["waist"] - e["waist"]) for p, e in both]),
            "step_diff": _median([p["step"] - e["step"] for p, e in both]),
            "close_step_slope": close_step_slope(both),
        }
    return out


def markdown(summary: dict[str, dict], command: str) -> str:
    cols = ["episodes", "policy_success", "policy_closed", "policy_planar_mm", "expert_planar_mm",
            "policy_planar_mm_success", "policy_planar_mm_miss", "policy_radial_mm_miss",
            "policy_tangential_mm_miss", "policy_height_mm", "expert_height_mm", "waist_diff_mrad", "step_diff",
            "close_step_slope"]
    lines = [f"Made by `{command}` (tuning seeds). Medians over the seeds where both closed the gripper; "
             "planar/height: tool point minus grasp point at the first closing command; waist_diff: "
             "|policy - expert| waist angle then; step_diff: policy's close step minus the expert's; "
             "`_success`/`_miss`: the policy's own successes and misses wherever it closed; radial/tangential: "
             "the misses' |offset| along and across the line from the waist axis to the grasp point; "
             "close_step_slope: the slope of the policy's close step on the expert's over the seeds (1: it "
             "closes when the target is reached, 0: at one step whatever the layout).", "",
             "| task | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for task, s in summary.items():
        lines.append(f"| {task} | " + " | ".join("–" if s[c] is None else f"{s[c]:.3g}" for c in cols) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    import shlex
    import sys

    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("run", type=Path, help="run folder written by `mgu train` (its best/ checkpoint)")
    p.add_argument("--rollouts", type=int, default=10, help="tuning seeds per task (default 10)")
    p.add_argument("--tasks", nargs="+", choices=C.TASK_NAMES, default=list(C.TASK_NAMES))
    p.add_argument("--out", type=Path, required=True, help="output prefix: writes .json and .md")
    args = p.parse_args(argv)
    command = "python -m research.grasp_diagnosis " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:]))
    records = compare(args.run, args.tasks, args.rollouts)
    summary = summarise(records)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps({"command": command, "summary": summary,
                                                         "episodes": records}, indent=1) + "\n")
    args.out.with_suffix(".md").write_text(markdown(summary, command))
    print(markdown(summary, command))


if __name__ == "__main__":
    main()
