"""Where a trained policy loses the layout: the task's object read out, in cm, from every stage of the policy.

    python -m research.perception runs/encoders/det --out results/encoders/det/perception

The scripted expert's episode of each (task, tuning seed) is rendered again and fed to the
policy open loop (the expert's frames, so every policy sees the same images) up to the step
where the expert closes the gripper. At two moments, ``start`` (step 0: the arm at home, the
layout is only in the images) and ``approach`` (the step before the expert starts to descend:
the arm above the object), a linear read-out (ridge, one intercept per task, leave-one-episode-
out in closed form, `research.latent_probe.ridge_loo_r2`'s model) is fitted from each stage to
the task's own object's x and y (`kitchen_sim.layout_targets.TASK_OBJECT`) and scored on the
held-out episode. The stages, in the order the information flows:

- ``<view> features``: the image part of the view's first FC layer (before h_{t-1} joins);
- ``<view> mean``: the view's latent mean mu^n_t;
- ``<view> sample``: one draw of z^n_t = mu^n_t + sqrt(v^n_t) * noise (what training feeds on,
  unless the run trained with ``sample_latents=false``);
- ``fused``: the fused latent mean; ``hidden``: the GRU state h_t;
- ``command``: the policy's own 5-D command at that step.

With ``--place`` a third moment, ``place`` (the step before the expert starts to lower what it
carries onto the goal), reads the goal instead of the object, for the tasks whose goal moves with
the layout (:data:`kitchen_sim.layout_targets.TASK_GOAL`: the pan for ``ball_transport`` and
``lid_closing``, the pot for ``lid_opening``; the sink of the other two is fixed): whether the policy still knows where to put
the object once it holds it.

The error is the root mean square over held-out episodes and both axes, in cm, per task; the
table gives its median over tasks. ``none`` (each task's mean position, held out the same way) is
what knowing nothing gives: about 1.4 cm on the benchmark's +-2.5 cm layouts. A stage at or above
``none`` has lost the object; the first stage where the error jumps is where it is lost.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.env import EnvPool
from kitchen_sim.image_scale import image_scale_of
from kitchen_sim.layout_targets import TASK_GOAL, TASK_OBJECT
from kitchen_sim.recording import record_episode
from kitchen_sim.scene import SceneIndex
from kitchen_sim.seeds import TUNING
from kitchen_sim.visual import ViewRenderer

SEED_SKIP = 3000  # tuning seeds from the 3,001st of each task: neither `mgu eval`'s nor the other probes'
ALPHAS = (0.1, 1.0, 10.0, 100.0, 1000.0, 1e4)
MOMENTS = ("start", "approach", "place")


def moment_steps(phases: list[str], place: bool = False) -> dict[str, int]:
    """The step of each moment in an expert episode's phase list (``place`` only when asked and
    the expert lowered something onto a goal)."""
    steps = {"start": 0, "approach": max(phases.index("descend") - 1, 0)}
    if place and "lower" in phases:
        steps["place"] = max(phases.index("lower") - 1, 0)
    return steps


def policy_stages(policy, frames: list[dict[str, np.ndarray]], task_index: int,
                  keep: dict[int, np.random.Generator]) -> dict[int, dict[str, np.ndarray]]:
    """Every stage of an MGU-family policy at the steps in ``keep``, fed ``frames`` in order; each
    kept step's latent sample draws its noise from the generator ``keep`` gives it."""
    import torch
    import torch.nn.functional as F

    from mgu_policy.mgu.encoders import images_to_float

    c = policy.config
    out: dict[int, dict[str, np.ndarray]] = {}
    with torch.inference_mode():
        hidden = torch.zeros(1, c.gru_hidden)
        onehot = F.one_hot(torch.tensor([task_index]), c.num_tasks).float()
        for t, images in enumerate(frames):
            features = [enc.features(images_to_float(torch.from_numpy(np.ascontiguousarray(images[cam]))).unsqueeze(0))
                        for cam, enc in policy.encoders.items()]
            s = policy.step(features, hidden, onehot, sample=False)
            command = policy.command(s.hidden, torch.tensor([task_index]), torch.tensor([t]))[0]
            if t in keep:
                noise = torch.from_numpy(keep[t].standard_normal(s.view_means.shape).astype(np.float32))
                sample = s.view_means + s.view_vars.sqrt() * noise
                stages = {}
                for i, cam in enumerate(c.camera_names):
                    stages[f"{cam} features"] = features[i][0].numpy()
                    stages[f"{cam} mean"] = s.view_means[0, i].numpy()
                    stages[f"{cam} sample"] = sample[0, i].numpy()
                stages["fused"] = s.fused_mean[0].numpy()
                stages["hidden"] = s.hidden[0].numpy()
                stages["command"] = command.numpy()
                out[t] = {k: v.astype(np.float64).copy() for k, v in stages.items()}
            hidden = s.hidden
    return out


def loo_rmse_cm(x: np.ndarray, y: np.ndarray, alphas=ALPHAS) -> float:
    """Leave-one-out RMSE (cm) of ridge predictions of ``y`` (N, 2) metres from ``x`` (N, F), one task.

    Columns are centred and scaled to unit variance (constant columns dropped); the intercept is
    free, the penalty picked from ``alphas`` by the same held-out error (a small optimism, the
    same for every stage). With ``x`` of zero columns the prediction is the held-out mean.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    n = len(y)
    if n < 3:
        raise ValueError(f"a leave-one-out read-out needs at least 3 episodes per task, got {n}")
    x = x - x.mean(axis=0)
    scale = x.std(axis=0)
    x = x[:, scale > 1e-9] / scale[scale > 1e-9]
    centring = np.full((n, n), 1.0 / n)
    best = np.inf
    for alpha in alphas if x.shape[1] else alphas[:1]:
        gram = x @ x.T
        hat = centring + gram @ np.linalg.inv(gram + alpha * np.eye(n)) if x.shape[1] else centring
        resid = (y - hat @ y) / (1 - np.diag(hat))[:, None]
        best = min(best, float(np.sqrt(np.mean(resid ** 2))) * 100)
    return best


def collect(policy, tasks: list[str], seeds: int, protocol: int = 1, place: bool = False) -> list[dict]:
    """One row per (task, seed): the object's (x, y), every stage at each moment and, with
    `place` for the tasks of :data:`kitchen_sim.layout_targets.TASK_GOAL`, the goal body's (x, y)
    at the ``place`` moment; the expert's episodes drawn under `protocol` (the run's own)."""
    views = ViewRenderer(image_scale=image_scale_of(policy.config.image_shapes))
    index = SceneIndex.build(views.model)
    rows = []
    rng = np.random.default_rng(0)
    place_rng = np.random.default_rng(1)  # apart, so that the two first moments draw as without --place
    with EnvPool() as envs:
        for task in tasks:
            task_index = C.TASK_NAMES.index(task)
            address = index.free_qpos[TASK_OBJECT[task]]
            for seed in TUNING.seeds(task, seeds, skip=SEED_SKIP):
                ep = record_episode(task, seed, render=False, envs=envs, protocol=protocol)
                steps = moment_steps(ep.phases, place and task in TASK_GOAL)
                last = max(steps.values())
                frames = [views.render(ep.sim_qpos[t], ep.sim_qvel[t]) for t in range(last + 1)]
                keep = {t: (place_rng if m == "place" else rng) for m, t in steps.items()}
                stages = policy_stages(policy, frames, task_index, keep)
                row = {"task": task, "seed": seed, "object": ep.sim_qpos[0, address:address + 2].tolist(),
                       "stages": {m: stages[t] for m, t in steps.items()}}
                if "place" in steps:
                    goal = index.free_qpos[TASK_GOAL[task]]
                    row["goal"] = ep.sim_qpos[steps["place"], goal:goal + 2].tolist()
                rows.append(row)
            print(f"{task}: {seeds} episodes", flush=True)
    views.close()
    return rows


def readouts(rows: list[dict]) -> dict[str, dict[str, dict[str, float]]]:
    """``{moment: {stage: {task: cm, ..., "median": cm}}}``, with ``none`` the held-out task mean;
    ``place`` (the goal, not the object) over the tasks whose every row has it, when any has."""
    result: dict[str, dict[str, dict[str, float]]] = {}
    for moment in MOMENTS:
        target = "goal" if moment == "place" else "object"
        tasks = [t for t in dict.fromkeys(r["task"] for r in rows)
                 if all(moment in r["stages"] for r in rows if r["task"] == t)]
        if not tasks:
            continue
        names = ["none", *next(r for r in rows if r["task"] == tasks[0])["stages"][moment]]
        table: dict[str, dict[str, float]] = {}
        for name in names:
            per_task = {}
            for task in tasks:
                mine = [r for r in rows if r["task"] == task]
                y = np.array([r[target] for r in mine])
                x = np.zeros((len(mine), 0)) if name == "none" else np.array([r["stages"][moment][name] for r in mine])
                per_task[task] = round(loo_rmse_cm(x, y), 3)
            table[name] = {**per_task, "median": round(statistics.median(per_task.values()), 3)}
        result[moment] = table
    return result


def markdown(run: Path, result: dict, seeds: int) -> str:
    lines = [f"The task's object read out from every stage of `{run}` (leave-one-episode-out ridge, cm; "
             f"{seeds} tuning seeds per task from the {SEED_SKIP + 1}st; `none` = knowing nothing"
             + ("; at `place` the goal's body instead, the pan or the pot" if "place" in result else "") + ").", ""]
    for moment, table in result.items():
        tasks = [k for k in next(iter(table.values())) if k != "median"]
        lines += [f"**{moment}**", "", "| stage | median | " + " | ".join(tasks) + " |",
                  "|---|---|" + "---|" * len(tasks)]
        lines += [f"| {name} | {cm['median']:.2f} | " + " | ".join(f"{cm[t]:.2f}" for t in tasks) + " |"
                  for name, cm in table.items()]
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="run folder of an MGU-family row written by `mgu train` (its best/)")
    p.add_argument("--tasks", nargs="+", choices=C.TASK_NAMES, default=list(C.TASK_NAMES))
    p.add_argument("--seeds", type=int, default=30, help="tuning seeds per task (default 30)")
    p.add_argument("--place", action="store_true",
                   help="also read the goal (the pan or the pot) at the step before the expert lowers what it carries")
    p.add_argument("--out", type=Path, required=True, help="output prefix: writes .json and .md")
    args = p.parse_args(argv)
    if args.seeds < 3:
        p.error(f"--seeds must be at least 3 (a leave-one-out fit per task), got {args.seeds}")
    from benchmarks.protocol.agents import mgu_run_policy
    from benchmarks.protocol.labels import agent_protocol

    policy, protocol = mgu_run_policy(p, args.run), agent_protocol(f"run:{args.run}")
    rows = collect(policy, args.tasks, args.seeds, protocol, args.place)
    result = readouts(rows)
    command = " ".join(["python -m research.perception", *(sys.argv[1:] if argv is None else argv)])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    Path(f"{args.out}.json").write_text(json.dumps({"run": str(args.run), "command": command, "protocol": protocol,
                                                    "seeds_per_task": args.seeds, "cm": result}, indent=1) + "\n")
    text = markdown(args.run, result, args.seeds)
    Path(f"{args.out}.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
