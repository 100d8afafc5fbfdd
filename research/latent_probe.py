"""Where does the object's position get lost: in the view encoders, or between the latents and the command?

    python -m research.latent_probe runs/recipe/proposed_corrnoise --out results/recipe/proposed_corrnoise/latent_probe

The sensitivity probe (`research.sensitivity`) says the MGU policies barely aim at the object.
This probe asks which part drops it. The scripted expert's episode of each (task, tuning seed) is
fed to the policy open loop up to the step where the expert closes the gripper (its frames, no
drift), and a linear read-out (ridge regression, leave-one-episode-out) is fitted from each of the
policy's internal quantities to what the grasp needs: the expert's waist command at the close
(which follows the object), and the object's x and y. Each task has its own free intercept, so
task identity explains nothing; R^2 compares the held-out errors with those of the task's mean
alone (0 = no better than it, 1 = exact; see :func:`ridge_loo_r2`). Read-outs from:

- each view's latent mean mu^n at step 0 (the GRU state is still zero there, so it is a function
  of that camera's first image alone: can the encoder see where the object is?);
- each view's mu^n, the fused mean, the GRU state h at the closing step;
- the policy's own waist command at the closing step (the linear read-out of the command itself).

Only step 0 is a clean test of the object: by the close, the expert has brought the arm to the
object in every frame, so a read-out there can come from the arm's pose as well (the copycat
route of `research.sensitivity`).

The same read-out from each camera's raw pixels at step 0 is the reference: what a linear map can
find in the image itself. With ``--control`` the same is done for an untrained policy of the same config (random weights,
seed 0): how much of an R^2 random features give. The ridge penalty is picked per read-out by the
same leave-one-out error over a fixed grid (a small optimism, the same for every read-out).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.env import EnvPool
from kitchen_sim.image_scale import image_scale_of
from kitchen_sim.recording import record_episode
from kitchen_sim.scene import SceneIndex
from kitchen_sim.seeds import TUNING
from kitchen_sim.tasks import make_task
from kitchen_sim.visual import ViewRenderer

SEED_SKIP = 2000  # tuning seeds from the 2,001st of each task: neither `mgu eval`'s nor the sensitivity probe's
ALPHAS = (0.1, 1.0, 10.0, 100.0, 1000.0, 1e4, 1e5)
TARGETS = ("expert_waist", "object_x", "object_y")


def episode_features(policy, views: ViewRenderer, index: SceneIndex, task: str, seed: int, envs: EnvPool,
                     protocol: int = 1) -> dict:
    """The policy's internal quantities on one expert episode (drawn under `protocol`), and the
    targets of the read-outs."""
    ep = record_episode(task, seed, render=False, envs=envs, protocol=protocol)
    k = ep.phases.index("close")
    task_index = C.TASK_NAMES.index(task)
    policy.reset()
    features: dict[str, list[float]] = {}
    pixels: dict[str, list[float]] = {}
    for t in range(k + 1):
        images = views.render(ep.sim_qpos[t], ep.sim_qvel[t])
        if t == 0:
            pixels = {f"{cam} pixels@step0": (images[cam].astype(np.float32) / 255).ravel()
                      for cam in policy.config.camera_names}
        action = policy.act(images, task_index)
        tele = policy.telemetry()
        moments = ("step0",) if t == 0 else ()
        moments += ("close",) if t == k else ()
        for moment in moments:
            for cam, mean in zip(policy.config.camera_names, tele["view_latents"], strict=True):
                features[f"{cam}@{moment}"] = mean.tolist()
        if t == k:
            features["fused@close"] = tele["fused_latent"].tolist()
            features["hidden@close"] = tele["hidden"].tolist()
            features["policy_waist@close"] = [float(action[0])]
    target = index.free_qpos[make_task(task).target]
    x, y = ep.sim_qpos[0, target:target + 2]
    return {"task": task, "seed": seed, "close_step": k, "expert_waist": float(ep.action[k, 0]),
            "object_x": float(x), "object_y": float(y),
            "features": {name: [round(v, 5) for v in values] for name, values in features.items()},
            "pixels": pixels}


def centred_per_group(values: np.ndarray, groups: list[str]) -> np.ndarray:
    """``values`` (N, ...) minus the mean of its group, row by row."""
    out = np.asarray(values, dtype=np.float64).copy()
    labels = np.asarray(groups)
    for g in dict.fromkeys(groups):
        out[labels == g] -= out[labels == g].mean(axis=0)
    return out


def group_projection(groups: list[str]) -> np.ndarray:
    """The hat matrix of one free intercept per group: 1/n_g within a group, 0 across."""
    labels = np.asarray(groups)
    same = labels[:, None] == labels[None, :]
    return same / same.sum(axis=1, keepdims=True)


def ridge_loo_r2(x: np.ndarray, y: np.ndarray, groups: list[str], alphas=ALPHAS) -> tuple[float, float]:
    """(R^2, alpha) of the leave-one-out predictions of ``y`` (N,) from ``x`` (N, F), per-group intercepts.

    The model is y = intercept of the group + x beta, ridge on beta only (the columns of ``x``, centred
    per group, scaled to unit variance; a constant column is left at zero). It is a linear smoother
    with hat matrix H = P + X (X'X + alpha I)^-1 X' (P: :func:`group_projection`), so the held-out
    residuals are exact in closed form, e_i = (y - H y)_i / (1 - H_ii). R^2 = 1 - SSE / SSE of the
    intercepts alone, both held out: 0 = no better than the held-out task mean, 1 = exact.
    """
    x = centred_per_group(x, groups)
    y = np.asarray(y, dtype=np.float64)
    scale = x.std(axis=0)
    x = np.divide(x, scale, out=np.zeros_like(x), where=scale > 1e-12)
    proj = group_projection(groups)
    if np.any(np.diag(proj) >= 1):
        raise ValueError("every task needs at least two episodes for a held-out fit")

    def held_out_sse(hat: np.ndarray) -> float:
        return float(np.sum(((y - hat @ y) / (1 - np.diag(hat))) ** 2))

    baseline = held_out_sse(proj)
    if baseline == 0:
        raise ValueError("the target does not vary within a task: nothing to read out")
    best = (-np.inf, alphas[0])
    gram = x @ x.T if x.shape[1] > x.shape[0] else None  # the dual form: an (N, N) solve, not (F, F)
    for alpha in alphas:
        if gram is not None:
            hat = proj + gram @ np.linalg.inv(gram + alpha * np.eye(len(y)))
        else:
            hat = proj + x @ np.linalg.solve(x.T @ x + alpha * np.eye(x.shape[1]), x.T)
        best = max(best, (1 - held_out_sse(hat) / baseline, alpha))
    return round(best[0], 3), best[1]


def readouts(rows: list[dict], key: str = "features") -> dict[str, dict[str, float]]:
    """R^2 of every feature set of ``rows[i][key]`` (row of the result) for every target (column),
    pooled over tasks."""
    groups = [r["task"] for r in rows]
    return {name: {target: ridge_loo_r2([r[key][name] for r in rows], [r[target] for r in rows], groups)[0]
                   for target in TARGETS}
            for name in rows[0][key]}


def collect(policy, tasks: list[str], seeds_per_task: int, protocol: int = 1) -> list[dict]:
    views = ViewRenderer(image_scale=image_scale_of(policy.config.image_shapes))
    index = SceneIndex.build(views.model)
    rows = []
    with EnvPool() as envs:
        for task in tasks:
            for seed in TUNING.seeds(task, seeds_per_task, skip=SEED_SKIP):
                rows.append(episode_features(policy, views, index, task, seed, envs, protocol))
            print(f"{task}: {seeds_per_task} episodes", flush=True)
    views.close()
    return rows


def untrained_twin(policy):
    """A policy of the same config and action statistics with fresh random weights (seed 0)."""
    import torch

    from mgu_policy.variants import build_policy

    torch.manual_seed(0)
    twin = build_policy(policy.config)
    twin.action_mean.copy_(policy.action_mean)
    twin.action_std.copy_(policy.action_std)
    return twin.eval()


def markdown(run: Path, results: dict[str, dict], seeds: int) -> str:
    lines = [f"Linear read-outs (leave-one-episode-out ridge R^2, centred per task) of `{run}`, {seeds} tuning "
             f"seeds per task from the {SEED_SKIP + 1}st, the expert's frames fed open loop up to its close.", ""]
    for label, table in results.items():
        lines += [f"**{label}**", "", "| read-out from | " + " | ".join(TARGETS) + " |",
                  "|---|" + "---|" * len(TARGETS)]
        lines += [f"| {name} | " + " | ".join(f"{r2[t]:.2f}" for t in TARGETS) + " |" for name, r2 in table.items()]
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="run folder of an MGU-family row written by `mgu train` (its best/)")
    p.add_argument("--tasks", nargs="+", choices=C.TASK_NAMES, default=list(C.TASK_NAMES))
    p.add_argument("--seeds", type=int, default=20, help="tuning seeds per task")
    p.add_argument("--control", action="store_true", help="also probe an untrained policy of the same config")
    p.add_argument("--out", type=Path, required=True, help="output prefix: writes .json and .md")
    args = p.parse_args(argv)
    if args.seeds < 3:
        p.error(f"--seeds must be at least 3 (a leave-one-out fit per task needs episodes), got {args.seeds}")
    from benchmarks.protocol.agents import mgu_run_policy
    from benchmarks.protocol.labels import agent_protocol

    policy, protocol = mgu_run_policy(p, args.run), agent_protocol(f"run:{args.run}")  # its own layouts
    policies = {"trained": policy, **({"untrained (control)": untrained_twin(policy)} if args.control else {})}
    episodes = {label: collect(pol, args.tasks, args.seeds, protocol) for label, pol in policies.items()}
    results = {label: readouts(rows) for label, rows in episodes.items()}
    results["pixels (what the images hold)"] = readouts(episodes["trained"], key="pixels")
    for rows in episodes.values():  # the JSON keeps the latents, not the images
        for row in rows:
            del row["pixels"]
    command = " ".join(["python -m research.latent_probe", *(sys.argv[1:] if argv is None else argv)])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    Path(f"{args.out}.json").write_text(json.dumps({"run": str(args.run), "command": command, "r2": results,
                                                    "episodes": episodes}) + "\n")
    text = markdown(args.run, results, args.seeds)
    Path(f"{args.out}.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
