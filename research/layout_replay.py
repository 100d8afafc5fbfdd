"""The privileged open-loop reference: what knowing the layout is worth, with no images and no feedback.

    python -m research.layout_replay --data data/noisy_corr --out results/encoders/reference/layout_replay

Per task and control step, a ridge regression from the episode's layout at reset (the 14 numbers
of `kitchen_sim.layout_targets`, read from the simulator) to the expert's command, fitted on the
dataset's training episodes; then, on tuning seeds, the env is reset under the dataset's protocol
(`kitchen_sim.protocols`), its true layout read (plus Gaussian error of ``--noise-cm`` on every
object position, if asked) and the fitted commands replayed open loop for the 60 steps. It is a
reference for the aiming study (results/encoders.md), not a policy: it reads the simulator's
state, which a policy never sees. 100 % says the layout is all a grasp needs at this spread; the
score against ``--noise-cm`` says how precisely a policy must read it. ``--model nearest``
replays instead the commands of the training episode whose layout is nearest: not linear in the
layout, it says how far the training layouts cover the layouts met (under protocol 2, where the
command bends with the layout, the ridge map cannot).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.dataset import manifest_recording, read_manifest
from kitchen_sim.env import EnvPool
from kitchen_sim.layout_targets import LAYOUT_DIM, episode_layout_targets, layout_from_qpos
from kitchen_sim.seeds import TUNING

SEED_SKIP = 4000  # tuning seeds from the 4,001st of each task: apart from `mgu eval`'s and the probes'


def training_layouts(data: Path) -> tuple[int, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """A dataset's protocol and, per task, its training episodes' layouts at reset ``(N, 14)`` and
    commands ``(N, T, 5)``."""
    import h5py

    manifest = read_manifest(Path(data))
    layouts: dict[str, list[np.ndarray]] = {}
    actions: dict[str, list[np.ndarray]] = {}
    for e in manifest["episodes"]:
        if e.get("split") != "train":
            continue
        path = Path(data) / e["file"]
        with h5py.File(path, "r") as f:
            actions.setdefault(e["task"], []).append(f["action"][()])
        layouts.setdefault(e["task"], []).append(episode_layout_targets(path)[0])
    if not actions:
        raise ValueError(f"{data} has no training episodes; record some with `mgu demos`")
    per_task = {t: (np.array(layouts[t], float), np.array(actions[t], float)) for t in actions}
    return manifest_recording(manifest).protocol, per_task


def _standardiser(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean, std = x.mean(axis=0), x.std(axis=0)
    std[std < 1e-9] = 1.0
    return mean, std


class LayoutRidge:
    """Per task and step, commands = layout @ W_t + b_t (ridge on standardised layouts)."""

    def __init__(self, data: Path, alpha: float = 1.0):
        self.protocol, per_task = training_layouts(data)  # replayed under the layouts it was fitted on
        self.models = {}
        for task, (x, y) in per_task.items():  # (N, 14), (N, T, 5)
            mean, std = _standardiser(x)
            z = (x - mean) / std
            flat = y.reshape(len(y), -1)
            coef = np.linalg.solve(z.T @ z + alpha * np.eye(z.shape[1]), z.T @ (flat - flat.mean(axis=0)))
            self.models[task] = (mean, std, coef, flat.mean(axis=0), y.shape[1:])

    def commands(self, task: str, layout: np.ndarray) -> np.ndarray:
        """``(T, 5)`` commands for one layout ``(14,)``."""
        mean, std, coef, bias, shape = self.models[task]
        return (bias + ((layout - mean) / std) @ coef).reshape(shape).astype(np.float32)


class LayoutNearest:
    """Per task, the commands of the training episode whose layout is nearest (standardised
    Euclidean distance over the 14 numbers): a reference that bends with the layout as far as the
    training layouts cover it, where the ridge map is linear."""

    def __init__(self, data: Path):
        self.protocol, self.episodes = training_layouts(data)
        self.scales = {task: _standardiser(x) for task, (x, _) in self.episodes.items()}

    def commands(self, task: str, layout: np.ndarray) -> np.ndarray:
        """``(T, 5)`` commands for one layout ``(14,)``."""
        (x, y), (_, std) = self.episodes[task], self.scales[task]
        nearest = int(np.argmin((((x - layout) / std) ** 2).sum(axis=1)))
        return y[nearest].astype(np.float32)


MODELS = {"ridge": LayoutRidge, "nearest": LayoutNearest}


def replay(model: LayoutRidge | LayoutNearest, task: str, seed: int, noise_cm: float, envs: EnvPool) -> dict:
    """One open-loop episode from the (noisy) true layout; its success and stages."""
    env = envs.get(task, protocol=model.protocol)
    env.reset(seed=seed)
    layout = layout_from_qpos(env.physics.data.qpos[None].copy())[0]
    if noise_cm > 0:
        rng = np.random.default_rng([seed, 23])
        layout[:12] += rng.normal(0.0, noise_cm / 100, size=12)
    info = {}
    for action in model.commands(task, layout):
        _, _, terminated, _, info = env.step(np.clip(action, C.ACTION_LOW, C.ACTION_HIGH))
        if terminated:
            break
    return {"task": task, "seed": seed, "success": bool(info.get("is_success")), "stages": info.get("stages")}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, required=True, help="dataset folder whose training episodes are fitted")
    p.add_argument("--seeds", type=int, default=20, help="tuning seeds per task (default 20)")
    p.add_argument("--noise-cm", type=float, nargs="+", default=[0.0, 0.5, 1.0, 2.0],
                   help="Gaussian error (cm) on every object position, one run each (default 0 0.5 1 2)")
    p.add_argument("--tasks", nargs="+", choices=C.TASK_NAMES, default=list(C.TASK_NAMES))
    p.add_argument("--model", choices=sorted(MODELS), default="ridge",
                   help="ridge: a per-step linear map from the layout (default); nearest: the nearest "
                        "training episode's commands")
    p.add_argument("--out", type=Path, required=True, help="output prefix: writes .json and .md")
    args = p.parse_args(argv)
    if not (args.data / "manifest.json").is_file():
        p.error(f"{args.data} holds no manifest.json; record a dataset with `mgu demos`")
    if any(not np.isfinite(n) or n < 0 for n in args.noise_cm):
        p.error(f"--noise-cm must be finite and >= 0, got {args.noise_cm}")
    model = MODELS[args.model](args.data)
    results = {}
    with EnvPool() as envs:
        for noise in args.noise_cm:
            rows = [replay(model, task, seed, noise, envs) for task in args.tasks
                    for seed in TUNING.seeds(task, args.seeds, skip=SEED_SKIP)]
            per_task = {t: sum(r["success"] for r in rows if r["task"] == t) for t in args.tasks}
            results[f"{noise:g}"] = {"k": sum(per_task.values()), "n": len(rows), "per_task": per_task, "rollouts": rows}
            print(f"noise {noise:g} cm: {results[f'{noise:g}']['k']}/{len(rows)}", flush=True)
    command = " ".join(["python -m research.layout_replay", *(sys.argv[1:] if argv is None else argv)])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    Path(f"{args.out}.json").write_text(json.dumps({"command": command, "protocol": model.protocol, "model": args.model,
                                                    "layout_dim": LAYOUT_DIM,
                                                    "seeds_per_task": args.seeds, "by_noise_cm": results}) + "\n")
    name = "ridge" if args.model == "ridge" else "nearest training episode"
    lines = [f"Layout -> command {name} replayed open loop (protocol {model.protocol}; {args.seeds} tuning seeds "
             f"per task from the {SEED_SKIP + 1}st; fitted on `{args.data}`'s training episodes). `{command}`", "",
             "| error on every position (cm) | success | " + " | ".join(args.tasks) + " |",
             "|---|---|" + "---|" * len(args.tasks)]
    for noise, r in results.items():
        lines.append(f"| {noise} | {r['k']}/{r['n']} | " + " | ".join(str(r["per_task"][t]) for t in args.tasks) + " |")
    Path(f"{args.out}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
