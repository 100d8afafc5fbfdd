"""Evaluation rollouts over (agent, task, seed, condition), cached, in a process pool.

Every rollout is a pure function of its arguments (agent, task, seed, condition and protocol) and
writes its own JSON file under `cache/<agent fingerprint>/<condition>/<task>/<seed>.json`
(protocol 2's under `cache/<agent fingerprint>/protocol2/...`), so an interrupted evaluation
resumes, and the outcome does not depend on the number of workers. Seeds come from
`kitchen_sim.seeds`: evaluation seeds (the same list for every model) or tuning seeds.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import signal
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np

from benchmarks.protocol.agents import Agent, PolicyError, make_agent
from benchmarks.protocol.plugin import PLUGIN_KIND, report_steps_to, spec_label
from kitchen_sim import constants as C
from kitchen_sim import seeds
from kitchen_sim.dataset import atomic_write_text
from kitchen_sim.env import EnvPool, KitchenEnv
from kitchen_sim.progress import progress_bar

DEFAULT_CACHE = Path("runs/rollout_cache")


def run_rollout(agent: Agent, env: KitchenEnv, seed: int, condition: str = "none",
                record_frames: bool = False) -> dict:
    """One 60-step episode of `agent` on `env`'s task and `seed` under `condition`.

    The condition wraps `env` for this episode only (`benchmarks.protocol.conditions`), so `env` can be
    reused for the next rollout; the agent begins with `env` itself, the observations it gets
    (and the recorded frames) are the wrapped ones. An agent's `PolicyError` ends the episode: the
    result is a failure with the message as its `error`.
    """
    from benchmarks.protocol.conditions import with_condition

    seen, options = with_condition(env, condition, seed)
    obs, info = seen.reset(seed=seed, options=options)
    gates, latents, frames, actions = [], [], [], []
    error = None
    try:
        agent.begin(env)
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
            obs, _, terminated, truncated, info = seen.step(action)
            agent.after_step()
            if terminated or truncated:
                break
    except PolicyError as err:  # a plug-in failed: this rollout is an error (a failure), the next one runs
        error = str(err)
    result = {"task": env.task.name, "seed": seed, "condition": condition,
              "success": error is None and bool(info["is_success"]),
              "stages": {k: bool(v) for k, v in info["stages"].items()}, "steps": len(actions),
              "physics_unstable": bool(info.get("physics_unstable", False)), "actions": actions}
    if error is not None:
        result["error"] = error
    if gates:
        result["gates"] = gates
    if latents:
        result["latents"] = latents
    if record_frames:
        result["frames"] = frames
    return result


class RolloutWorker:
    """What a process keeps between rollouts: one env per task and one agent per spec.

    `evaluate` makes one for its serial path; each pool worker process makes one in the pool
    initializer and keeps it in `_WORKER` (the worker's state) for all of its jobs.
    """

    def __init__(self):
        self.envs = EnvPool()
        self._agents: dict[str, Agent] = {}

    def agent(self, spec: str) -> Agent:
        if spec not in self._agents:
            self._agents[spec] = make_agent(spec)
        return self._agents[spec]

    def run(self, job: tuple) -> dict:
        """Roll out (spec, task, seed, condition[, protocol]) and write the result to the job's path."""
        spec, task, seed, condition, path, protocol = _unpack(job)
        agent = self.agent(spec)
        result = run_rollout(agent, self.envs.get(task, agent.image_scale, protocol), seed, condition)
        if protocol != 1:  # absent under protocol 1, whose results stay as they were
            result["protocol"] = protocol
        atomic_write_text(Path(path), json.dumps(result))
        return result

    def close(self) -> None:
        self.envs.close()


_WORKER: RolloutWorker | None = None  # a pool worker process's state, made by _worker_init


def _worker_init(step=None) -> None:
    global _WORKER
    os.environ.setdefault("LP_NUM_THREADS", "1")
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: leaving the pool terminates it
    if step is not None:
        report_steps_to(step)
    _WORKER = RolloutWorker()


def run_in_pool(jobs: list[tuple], workers: int, record: Callable[[dict], None]) -> None:
    """Run `jobs` in `workers` spawned processes, `record`ing each result as it comes.

    A worker process that dies (a plug-in that segfaults or kills itself, the kernel's OOM killer)
    does not hang the evaluation: the jobs not yet done then run one at a time in a fresh worker,
    and the job whose worker dies is recorded as an error rollout naming the step it reached (a
    plug-in's) or, for the project's own agents, stops the evaluation with a `RuntimeError`.
    """
    ctx = mp.get_context("spawn")
    pending = {job[4]: job for job in jobs}
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init)
    try:
        futures = {pool.submit(_pool_job, job): job for job in jobs}
        for future in as_completed(futures):
            res = future.result()
            del pending[futures[future][4]]
            record(res)
    except BrokenProcessPool:
        pass
    finally:  # Ctrl-C: the rollouts not started are dropped, the running ones (about a second) finish
        pool.shutdown(wait=True, cancel_futures=True)
    step = ctx.Value("i", -1)
    while pending:  # after a worker died: one job at a time, each in a worker that may die alone
        with ProcessPoolExecutor(1, mp_context=ctx, initializer=_worker_init, initargs=(step,)) as pool:
            while pending:
                job = next(iter(pending.values()))
                done = _cached(job)
                if done is None:
                    step.value = -1
                    try:
                        done = pool.submit(_pool_job, job).result()
                    except BrokenProcessPool:
                        record(_died(job, step.value))
                        del pending[job[4]]
                        break
                record(done)
                del pending[job[4]]


def _cached(job: tuple) -> dict | None:
    """The result a worker wrote for `job` before its pool broke, or None."""
    try:
        return json.loads(Path(job[4]).read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _unpack(job: tuple) -> tuple:
    """A job's (spec, task, seed, condition, path, protocol); a five-field job is protocol 1's."""
    return (*job, 1) if len(job) == 5 else tuple(job)


def _died(job: tuple, step: int) -> dict:
    """The error rollout of a job whose worker process died (cached like any rollout)."""
    spec, task, seed, condition, path, _ = _unpack(job)
    if spec.partition(":")[0] != PLUGIN_KIND:
        raise RuntimeError(f"the rollout worker died rolling out {spec_label(spec)} on {task} seed {seed} "
                           "(killed, e.g. out of memory?); run the command again: finished rollouts are cached")
    where = f"at step {step}" if step >= 0 else "before its first step"
    result = {"task": task, "seed": seed, "condition": condition, "success": False, "stages": {},
              "steps": max(step, 0), "physics_unstable": False, "actions": [],
              "error": f"the plug-in's process died {where} (a crash, or it killed itself); fix act() there"}
    atomic_write_text(Path(path), json.dumps(result))
    return result


def _pool_job(job: tuple) -> dict:
    """`RolloutWorker.run` in a pool worker, with the worker's envs and agents."""
    return _WORKER.run(job)


def plan_rollouts(spec: str, tasks: Iterable[str], rollouts: int, conditions: Iterable[str] = ("none",),
                  cache: Path = DEFAULT_CACHE, seed_range: str = "evaluation", protocol: int = 1
                  ) -> tuple[list[tuple], dict[tuple[str, str, int], dict]]:
    """The rollouts of agent `spec` on every (task, seed, condition): those to run, those cached.

    An unreadable cache file is deleted and its rollout planned again. `evaluate` runs the plan
    in this machine's pool; `benchmarks.study.engine` runs it in Dask tasks.

    Args:
        spec: the agent (`benchmarks.protocol.agents.make_agent`).
        tasks: task names.
        rollouts: seeds per task, the first of the range.
        conditions: observation conditions (`benchmarks.protocol.conditions`).
        cache: the cache folder; results lie in `cache/<agent fingerprint>/<condition>/<task>/<seed>.json`.
        seed_range: "evaluation" (reported results) or "tuning" (choosing hyperparameters).
        protocol: the layouts (`kitchen_sim.protocols`); protocol 2's rollouts are cached under
            `cache/<agent fingerprint>/protocol2/`, protocol 1's where they always were.

    Returns:
        (jobs, cached): the jobs still to run, `(spec, task, seed, condition, path)` (and the
        protocol as a sixth field when it is not 1), and the cached results keyed
        `(condition, task, seed)`.

    Raises:
        ValueError: an unknown seed range, task, condition or protocol, or a policy trained under
            another protocol than `protocol`.
    """
    from benchmarks.protocol.agents import agent_fingerprint
    from benchmarks.protocol.conditions import check_condition

    if seed_range not in seeds.ROLLOUT_RANGES:
        raise ValueError(f"unknown seed range {seed_range!r}; valid: {', '.join(seeds.ROLLOUT_RANGES)}")
    seed_list = seeds.seed_range(seed_range).seeds
    tasks, conditions = list(tasks), list(conditions)
    for t in tasks:
        if t not in C.TASK_NAMES:
            raise ValueError(f"unknown task {t!r}; valid tasks: {', '.join(C.TASK_NAMES)}")
    for c in conditions:
        check_condition(c)
    from benchmarks.protocol.labels import check_agent_protocol

    check_agent_protocol(spec, protocol)
    root = Path(cache) / agent_fingerprint(spec)
    if protocol != 1:
        root = root / f"protocol{protocol}"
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
                jobs.append((spec, task, seed, cond, str(path)) + ((protocol,) if protocol != 1 else ()))
    return jobs, results


def evaluate(spec: str, tasks: Iterable[str], rollouts: int, conditions: Iterable[str] = ("none",),
             workers: int = 1, cache: Path = DEFAULT_CACHE, progress: bool = True,
             on_result: Callable[[dict], None] | None = None, seed_range: str = "evaluation",
             protocol: int = 1) -> list[dict]:
    """Rollouts of agent `spec` on every (task, seed, condition); cached results are reused.

    `seed_range` is "evaluation" (reported results) or "tuning" (choosing hyperparameters);
    `protocol` picks the layouts (`kitchen_sim.protocols`).
    """
    tasks, conditions = list(tasks), list(conditions)
    jobs, results = plan_rollouts(spec, tasks, rollouts, conditions, cache, seed_range, protocol)
    seed_list = seeds.seed_range(seed_range).seeds
    bar = progress_bar(len(jobs) + len(results), f"eval {spec_label(spec)}", unit="rollout", initial=len(results),
                       disable=not progress)
    def record(res: dict) -> None:
        results[(res["condition"], res["task"], res["seed"])] = res
        bar.update()

    if workers > 1 and len(jobs) > 1:
        run_in_pool(jobs, workers, record)
    elif jobs:
        worker = RolloutWorker()
        try:
            for job in jobs:
                record(worker.run(job))
        finally:
            worker.close()
    bar.close()
    ordered = [results[(c, t, s)] for c in conditions for t in tasks for s in seed_list(t, rollouts)]
    if on_result:
        for r in ordered:
            on_result(r)
    return ordered
