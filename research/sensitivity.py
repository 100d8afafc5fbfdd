"""Does a policy look at the object or at its own arm? Its command's response to each, moved in the images.

    python -m research.sensitivity runs/recipe/proposed_corrnoise --out results/recipe/proposed_corrnoise/sensitivity

The scripted expert's episode of each (task, tuning seed) is rendered again up to the step where
the expert closes the gripper, and fed to the policy open loop, five times over: as it was, with
the task's object moved sideways (tangentially about the waist axis) by +-`delta` metres in every
frame, and with the arm turned about the waist by +-`delta / r` radians in every frame (r: the
grasp point's distance from the waist axis), the object left where it is. Only the images change;
the physics is not run again. With `--training-layouts DATA` the probe uses the first seeds of each
task's training split in DATA's manifest instead: the layouts the policy was trained on, where a
policy that memorised its episodes through other cues (the other objects' places) still shows a
low object gain. Three gains of the command at the closing step:

- object gain: the waist command's change over the change the object needs (delta / r). 1 = it
  follows the object exactly; 0 = it ignores where the object is.
- arm gain: the waist command's change over the arm's turn. 0 = it aims at the object wherever it
  sees its arm; 1 = it continues its own arm's motion (the "copycat" shortcut of a policy without
  joint angles).
- reach gain: with the object moved radially (away from and towards the waist axis) by
  +-`delta`, the change of the shoulder, elbow and wrist commands projected on the change the
  arm's inverse kinematics needs to reach it (same height and tool pitch as the expert's command).
  1 = it reaches as far as the object moved; 0 = its reach ignores the object's distance.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim import kinematics
from kitchen_sim.env import EnvPool
from kitchen_sim.recording import record_episode
from kitchen_sim.scene import OBJECTS, SceneIndex
from kitchen_sim.seeds import TUNING
from kitchen_sim.tasks import make_task
from kitchen_sim.visual import ViewRenderer

SEED_SKIP = 1000  # tuning seeds from the 1,001st of each task: not the ones `mgu eval` scores


def close_step(phases: list[str]) -> int:
    """The first step at which the expert commands the close."""
    return phases.index("close")


def waist_geometry(views: ViewRenderer, qpos: np.ndarray) -> tuple[float, float]:
    """(radius, azimuth) of the tool point about the waist axis in the state `qpos` (kinematics only)."""
    import mujoco  # here: kitchen_sim (imported above) chooses MUJOCO_GL before mujoco loads

    m, d = views.model, views.data
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    axis = d.xanchor[m.joint("waist").id][:2].copy()
    tool = d.site_xpos[m.site(C.TOOL_SITE).id][:2] - axis
    return float(np.hypot(*tool)), float(np.arctan2(tool[1], tool[0]))


def command_at(policy, views: ViewRenderer, qpos: np.ndarray, qvel: np.ndarray, task_index: int) -> np.ndarray:
    """The policy's command at the last of the states `qpos`, fed every one in order."""
    policy.reset()
    for q, v in zip(qpos, qvel, strict=True):
        action = policy.act(views.render(q, v), task_index)
    return np.asarray(action, dtype=float)


def reach_change(joints: np.ndarray, delta: float) -> np.ndarray:
    """The change of (shoulder, elbow, wrist_angle) that moves the tool point of the joint angles
    `joints` (waist, shoulder, elbow, wrist_angle) from `delta` nearer to `delta` farther from the
    waist axis, at the same height and tool pitch (:mod:`kitchen_sim.kinematics`)."""
    tool, pitch = kinematics.forward(joints)
    radius = float(np.hypot(tool[0], tool[1]))
    far = kinematics.inverse(np.array([radius + delta, 0.0, tool[2]]), pitch)
    near = kinematics.inverse(np.array([radius - delta, 0.0, tool[2]]), pitch)
    return (far - near)[1:4]


def probe_episode(policy, views: ViewRenderer, index: SceneIndex, task: str, seed: int, envs: EnvPool,
                  delta: float, move: tuple[str, ...] | None = None, protocol: int = 1) -> dict:
    """The two gains of one expert episode (see the module docstring); with `move`, the object
    gain is that of moving those bodies (e.g. ``("pot", "lid_a")``, a prop the task never
    touches, with what rests on it) instead of the task's object: an aiming policy ignores them.
    The episode is the expert's under `protocol` (the run's own)."""
    ep = record_episode(task, seed, render=False, envs=envs, protocol=protocol)
    k = close_step(ep.phases)
    qpos, qvel = ep.sim_qpos[:k + 1].copy(), ep.sim_qvel[:k + 1]
    radius, azimuth = waist_geometry(views, qpos[k])
    sideways = np.array([-np.sin(azimuth), np.cos(azimuth)])  # +delta turns the needed waist by +delta/r
    turn = delta / radius
    task_index = C.TASK_NAMES.index(task)
    moved_bodies = move or (make_task(task).target,)
    waist = index.arm_qpos[0]

    outward = np.array([np.cos(azimuth), np.sin(azimuth)])  # +delta: the object farther from the waist

    def moved(what: str, sign: float) -> np.ndarray:
        q = qpos.copy()
        if what == "arm":
            q[:, waist] += sign * turn
        else:
            step = sign * delta * (sideways if what == "object" else outward)
            for body in moved_bodies:
                q[:, index.free_qpos[body]:index.free_qpos[body] + 2] += step
        return command_at(policy, views, q, qvel, task_index)

    nominal = command_at(policy, views, qpos, qvel, task_index)
    obj = (moved("object", 1)[0] - moved("object", -1)[0]) / (2 * turn)
    arm = (moved("arm", 1)[0] - moved("arm", -1)[0]) / (2 * turn)
    try:
        needed = reach_change(ep.action[k, :4].astype(float), delta)
    except kinematics.UnreachableError:  # the grasp is at the edge of the arm's reach: no reach gain
        reach = None
    else:
        got = (moved("reach", 1) - moved("reach", -1))[1:4]
        reach = round(float(got @ needed / (needed @ needed)), 3)
    return {"task": task, "seed": seed, "close_step": k, "radius_m": round(radius, 4),
            "expert_waist": float(ep.action[k, 0]), "policy_waist": float(nominal[0]),
            "object_gain": round(obj, 3), "arm_gain": round(arm, 3), "reach_gain": reach}


def training_seeds(data_dir: Path, task: str, n: int) -> list[int]:
    """The first `n` seeds of `task`'s training split in the dataset's manifest.

    Raises:
        ValueError: the manifest is missing, or holds fewer than `n` training episodes of `task`.
    """
    manifest = Path(data_dir) / "manifest.json"
    if not manifest.exists():
        raise ValueError(f"{data_dir} has no manifest.json: give the dataset the run was trained on")
    seeds = sorted(e["seed"] for e in json.loads(manifest.read_text())["episodes"]
                   if e["task"] == task and e["split"] == "train")
    if len(seeds) < n:
        raise ValueError(f"{data_dir} holds {len(seeds)} training episodes of {task!r}, asked for {n}")
    return seeds[:n]


def probe(run: Path, tasks: list[str], seeds_per_task: int, delta: float,
          training_layouts: Path | None = None, move: tuple[str, ...] | None = None,
          protocol: int = 1) -> list[dict]:
    """`probe_episode` of the run's policy on each task's seeds, the expert's episodes drawn under
    `protocol` (give the run's own)."""
    from benchmarks.protocol.agents import PolicyAgent

    agent = PolicyAgent(run / "best")
    policy, views = agent.policy, ViewRenderer(image_scale=agent.image_scale)
    index = SceneIndex.build(views.model)
    rows = []
    with EnvPool() as envs:
        for task in tasks:
            seeds = (TUNING.seeds(task, seeds_per_task, skip=SEED_SKIP) if training_layouts is None
                     else training_seeds(training_layouts, task, seeds_per_task))
            for seed in seeds:
                rows.append(probe_episode(policy, views, index, task, seed, envs, delta, move, protocol))
                print(f"{task} {seed}: object gain {rows[-1]['object_gain']:+.2f}, arm gain {rows[-1]['arm_gain']:+.2f}",
                      flush=True)
    views.close()
    return rows


def summarise(rows: list[dict]) -> dict[str, dict[str, float]]:
    """Median gains per task and over all episodes; the reach gain's over the episodes that have
    one (None where none has)."""
    groups = {t: [r for r in rows if r["task"] == t] for t in dict.fromkeys(r["task"] for r in rows)}
    groups["all"] = rows

    def median(values: list) -> float | None:
        values = [v for v in values if v is not None]
        return round(float(np.median(values)), 3) if values else None

    return {name: {"episodes": len(rs), **{g: median([r.get(g) for r in rs])
                                           for g in ("object_gain", "arm_gain", "reach_gain")}}
            for name, rs in groups.items()}


def _cell(gain: float | None) -> str:
    return "-" if gain is None else f"{gain:.2f}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="run folder written by `mgu train` (its best/ checkpoint)")
    p.add_argument("--tasks", nargs="+", choices=C.TASK_NAMES, default=list(C.TASK_NAMES))
    p.add_argument("--seeds", type=int, default=4, help="episodes per task (tuning seeds, or training layouts)")
    p.add_argument("--training-layouts", type=Path, metavar="DATA",
                   help="probe the first seeds of each task's training split in DATA instead of tuning seeds")
    p.add_argument("--move", nargs="+", choices=OBJECTS, metavar="BODY",
                   help="move these bodies (a prop the task never touches) for the object gain instead of the task's object")
    p.add_argument("--delta", type=float, default=0.01, help="sideways move of the object, metres")
    p.add_argument("--out", type=Path, required=True, help="output prefix: writes .json and .md")
    args = p.parse_args(argv)
    if not (args.run / "best").exists():
        p.error(f"{args.run} holds no trained checkpoint (no best/); train one with `mgu train`")
    if not 0 < args.delta <= 0.05:
        p.error(f"--delta must be in (0, 0.05] metres, got {args.delta}")
    from benchmarks.protocol.labels import agent_protocol

    protocol = agent_protocol(f"run:{args.run}")  # probed on the layouts it was trained on
    try:
        seeds_told = (f"{args.seeds} tuning seeds per task from the {SEED_SKIP + 1}st" if args.training_layouts is None
                      else f"the first {args.seeds} training layouts per task of `{args.training_layouts}`")
        rows = probe(args.run, args.tasks, args.seeds, args.delta, args.training_layouts,
                     tuple(args.move) if args.move else None, protocol)
    except ValueError as err:
        p.error(str(err))
    summary = summarise(rows)
    command = " ".join(["python -m research.sensitivity", *(sys.argv[1:] if argv is None else argv)])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    Path(f"{args.out}.json").write_text(json.dumps({"run": str(args.run), "delta_m": args.delta, "command": command,
                                                    "protocol": protocol,
                                                    "summary": summary, "episodes": rows}, indent=1) + "\n")
    moved = ", ".join(args.move) if args.move else "the task's object"
    lines = [f"The command's response at the expert's closing step, `{args.run}`, {seeds_told}, "
             f"{moved} moved by +-{args.delta * 100:g} cm sideways (waist: object and arm gain) and radially "
             "(shoulder, elbow, wrist: reach gain) (medians; object and reach gain 1 and arm gain 0 "
             "= it aims at the object).", "", "| task | episodes | object gain | arm gain | reach gain |",
             "|---|---|---|---|---|"]
    lines += [f"| {name} | {s['episodes']} | {s['object_gain']:.2f} | {s['arm_gain']:.2f} | {_cell(s['reach_gain'])} |"
              for name, s in summary.items()]
    Path(f"{args.out}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
