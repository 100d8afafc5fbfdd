"""Evaluation rollouts over (agent, task, seed, condition), cached, in a process pool.

Every rollout is a pure function of its four arguments and writes its own JSON file under
`cache/<agent fingerprint>/<condition>/<task>/<seed>.json`, so an interrupted evaluation
resumes, and the outcome does not depend on the number of workers. Seeds come from
`kitchen_sim.seeds`: evaluation seeds (the same list for every model) or tuning seeds.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import signal
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from kitchen_sim import constants as C
from kitchen_sim import seeds

DEFAULT_CACHE = Path("runs/rollout_cache")


def run_rollout(agent, task: str, seed: int, condition: str = "none", record_frames: bool = False) -> dict:
    """One 60-step episode of `agent` on (task, seed) under `condition`."""
    from benchmarks.conditions import apply_condition
    from kitchen_sim.recording import get_env

    env = get_env(task)
    options = apply_condition(env, condition, seed)
    obs, info = env.reset(seed=seed, options=options)
    agent.begin(env)
    gates, latents, frames, actions = [], [], [], []
    for _ in range(C.EPISODE_STEPS):
        action = agent.act(obs)
        actions.append(np.asarray(action, dtype=np.float64).tolist())
        tele = agent.telemetry()
        if "gate_weights" in tele:  # MGU family: (V, D) gate, per-view and fused latents
            gates.append(np.asarray(tele["gate_weights"]).round(5).tolist())
        if "view_latents" in tele:
            latents.append({"views": np.asarray(tele["view_latents"]).round(5).tolist(),
                            "fused": np.asarray(tele["fused_latent"]).round(5).tolist()})
        if record_frames:
            frames.append(obs["pixels"])
        obs, _, terminated, truncated, info = env.step(action)
        agent.after_step()
        if terminated or truncated:
            break
    env.pixel_filter = None
    result = {"task": task, "seed": seed, "condition": condition, "success": bool(info["is_success"]),
              "stages": {k: bool(v) for k, v in info["stages"].items()}, "steps": len(actions),
              "physics_unstable": bool(info.get("physics_unstable", False)), "actions": actions}
    if gates:
        result["gates"] = gates
    if latents:
        result["latents"] = latents
    if record_frames:
        result["frames"] = frames
    return result


_AGENTS: dict[str, object] = {}


def _worker_init() -> None:
    os.environ.setdefault("LP_NUM_THREADS", "1")
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: leaving the pool terminates it


def _job(args: tuple[str, str, int, str, str]) -> dict:
    spec, task, seed, condition, path = args
    from benchmarks.agents import make_agent

    if spec not in _AGENTS:
        _AGENTS[spec] = make_agent(spec)
    result = run_rollout(_AGENTS[spec], task, seed, condition)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(result))
    os.replace(tmp, out)
    return result


def evaluate(spec: str, tasks: Iterable[str], rollouts: int, conditions: Iterable[str] = ("none",),
             workers: int = 1, cache: Path = DEFAULT_CACHE, progress: bool = True,
             on_result: Callable[[dict], None] | None = None, seed_range: str = "evaluation") -> list[dict]:
    """Rollouts of agent `spec` on every (task, seed, condition); cached results are reused.

    `seed_range` is "evaluation" (reported results) or "tuning" (choosing hyperparameters).
    """
    from benchmarks.agents import agent_fingerprint
    from benchmarks.conditions import check_condition

    if seed_range not in seeds.ROLLOUT_RANGES:
        raise ValueError(f"unknown seed range {seed_range!r}; valid: {', '.join(seeds.ROLLOUT_RANGES)}")
    seed_list = seeds.seed_range(seed_range).seeds

    tasks, conditions = list(tasks), list(conditions)
    for t in tasks:
        if t not in C.TASK_NAMES:
            raise ValueError(f"unknown task {t!r}; valid tasks: {', '.join(C.TASK_NAMES)}")
    for c in conditions:
        check_condition(c)
    root = Path(cache) / agent_fingerprint(spec)
    jobs, results = [], {}
    for cond in conditions:
        for task in tasks:
            for seed in seed_list(task, rollouts):
                path = root / cond / task / f"{seed}.json"
                key = (cond, task, seed)
                if path.is_file():
                    try:
                        results[key] = json.loads(path.read_text())
                        continue
                    except json.JSONDecodeError:
                        path.unlink()
                jobs.append((spec, task, seed, cond, str(path)))
    bar = tqdm(total=len(jobs) + len(results), initial=len(results), desc=f"eval {spec}", unit="rollout",
               disable=not progress)
    if workers > 1 and len(jobs) > 1:
        with mp.get_context("spawn").Pool(workers, initializer=_worker_init) as pool:
            for res in pool.imap_unordered(_job, jobs):
                results[(res["condition"], res["task"], res["seed"])] = res
                bar.update()
    else:
        for job in jobs:
            res = _job(job)
            results[(res["condition"], res["task"], res["seed"])] = res
            bar.update()
    bar.close()
    ordered = [results[(c, t, s)] for c in conditions for t in tasks for s in seed_list(t, rollouts)]
    if on_result:
        for r in ordered:
            on_result(r)
    return ordered
