"""Generate a demonstration dataset headless: a process pool of expert episodes, resumable.

Seeds of task k are the demo seeds of `kitchen_sim.seeds`: 100,000 k, 100,000 k + 1, ...
An episode whose expert fails is never saved: it is recorded in `failures.json` and the next
seed is tried. The first `per_task` successful seeds of a task form its dataset, the last
`val_per_task` of them (by seed) the validation split. Files already present and valid are
kept, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import signal
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

from kitchen_sim import constants as C
from kitchen_sim.dataset import (
    MANIFEST,
    atomic_write_bytes,
    episode_path,
    episode_recording,
    manifest_recording,
    sha256,
    write_episode,
    write_manifest,
)
from kitchen_sim.env import EnvPool
from kitchen_sim.lock import folder_lock
from kitchen_sim.progress import progress_bar
from kitchen_sim.recording_settings import RecordingSettings
from kitchen_sim.seeds import DEMO
from kitchen_sim.validation import check_episode

FAILURES = "failures.json"



class ExpertFailedError(RuntimeError):
    """The expert failed on every remaining demo seed of a task: no dataset of that size exists."""


_WORKER_ENVS: EnvPool | None = None  # a pool worker process's state, made by _init_worker


def _init_worker() -> None:
    global _WORKER_ENVS
    os.environ.setdefault("LP_NUM_THREADS", "1")
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it terminates the pool
    _WORKER_ENVS = EnvPool()


@dataclass(frozen=True)
class DemoJob:
    """One demonstration to record: (task, seed) under a dataset's settings, into `root`."""

    root: str
    task: str
    seed: int
    recording: RecordingSettings


def _pool_run(job: DemoJob) -> tuple[str, int, bool, dict, str | None]:
    """`_run` in a pool worker, with the worker's envs."""
    return _run(job, _WORKER_ENVS)


def _run(job: DemoJob, envs: EnvPool) -> tuple[str, int, bool, dict, str | None]:
    """Record (task, seed) with the job's recording settings; write the episode file if the
    expert succeeded.

    Returns (task, seed, success, stages, sha256 of the file); a failure has no file, and its
    stages carry the reason under `error` when the episode stopped early.
    """
    from kitchen_sim.recording import record_episode

    r, task, seed = job.recording, job.task, job.seed
    ep = record_episode(task, seed, envs=envs, noise_std=r.noise_std, noise_corr_steps=r.noise_corr_steps,
                        layout_spread=r.layout_spread, image_scale=r.image_scale, grasp_miss_rate=r.grasp_miss_rate,
                        protocol=r.protocol)
    if not ep.success:
        return task, seed, False, dict(ep.stages, **({"error": ep.error} if ep.error else {})), None
    path = write_episode(Path(job.root), ep)
    return task, seed, True, ep.stages, sha256(path)


def generate(out: Path, per_task: int = 36, val_per_task: int = 4, tasks: Iterable[str] = C.TASK_NAMES,
             workers: int = 2, progress: bool = True, noise_std: float = 0.0, noise_corr_steps: float = 0.0,
             layout_spread: float = 1.0, wait_s: float = 0.0, image_scale: float = 1.0,
             grasp_miss_rate: float = 0.0, protocol: int = 1) -> dict:
    """Write (or complete) a dataset under `out`, holding its folder lock meanwhile.

    Args:
        per_task: successful episodes per task.
        val_per_task: how many of them (the highest seeds) form the validation split.
        workers: processes recording episodes; below 2, this process records them.
        progress: show a tqdm bar.
        noise_std: > 0 records recovery demonstrations (`kitchen_sim.recording`): noise of that
            std (rad) on the executed arm targets, the clean expert command as the label. A
            dataset holds one noise level: completing one recorded with another is refused.
        noise_corr_steps: 0 for white noise, else its correlation time in control steps
            (`kitchen_sim.recording.arm_noise`); part of the noise level.
        layout_spread: the objects' position range in units of the benchmark's (0 to
            MAX_LAYOUT_SPREAD; 1, the benchmark's layouts). Like the noise, one per dataset.
        image_scale: the images' size in units of the benchmark's (`kitchen_sim.image_scale`; 1,
            the paper's 48x48 and 48x64). An option apart from the benchmark; one per dataset.
        grasp_miss_rate: the chance, per episode, that its first grasp is pushed off the object so
            that it shows the expert's re-grasp (`kitchen_sim.grasp_miss`); 0 to 1, one per dataset.
        protocol: which starting layouts the episodes are drawn from (`kitchen_sim.protocols`); one
            per dataset.
        wait_s: how long to wait for another process writing `out` to let go of its lock
            (`kitchen_sim.lock.exclusive`); 0 refuses at once.

    Returns:
        The summary: `episodes`, `failures` (failed seeds per task, over all runs), `noise_std`,
        `noise_corr_steps`, `layout_spread`, `image_scale`, `grasp_miss_rate`, `protocol` and `out`.

    Raises:
        ValueError: an unknown task, `val_per_task` outside [0, `per_task`), `noise_std` outside
            [0, MAX_NOISE_STD], `layout_spread` outside [0, MAX_LAYOUT_SPREAD], an image scale
            `kitchen_sim.image_scale.camera_shapes` refuses, a miss rate outside [0, 1], or a noise
            level, layout spread, image scale or miss rate other than the one already in `out`.
        RuntimeError: the expert failed on so many seeds of a task that the demo range ran out.
        LockedError: another live process is writing into `out` (still, after `wait_s`).
    """
    out = Path(out)
    tasks = list(tasks)
    for t in tasks:
        if t not in C.TASK_NAMES:
            raise ValueError(f"unknown task {t!r}; valid tasks: {', '.join(C.TASK_NAMES)}")
    if not 0 <= val_per_task < per_task:
        raise ValueError(f"val_per_task must be in [0, per_task), got {val_per_task} with per_task={per_task}")
    recording = RecordingSettings(noise_std, noise_corr_steps, layout_spread, image_scale,
                                  grasp_miss_rate, protocol)  # every value checked before anything is written
    with folder_lock(out, f"mgu demos --out {out}", wait_s=wait_s):
        return _generate(out, per_task, val_per_task, tasks, workers, progress, recording)


def _remove_temporaries(out: Path, tasks: list[str]) -> None:
    """Temporary files of interrupted atomic writes (only ever ours: the folder is locked)."""
    for stray in [*out.glob(".*.tmp"), *(p for t in tasks for p in (out / t).glob(".*.tmp"))]:
        stray.unlink(missing_ok=True)


def _generate(out: Path, per_task: int, val_per_task: int, tasks: list[str], workers: int,
              progress: bool, recording: RecordingSettings) -> dict:
    # Long on purpose: keeping what a resume may keep, recording the rest and writing the
    # manifest are one transaction, and its one try block cleans up on every way out.
    manifest = out / MANIFEST
    if manifest.is_file():
        before = manifest_recording(json.loads(manifest.read_text()))
        if before != recording:
            raise ValueError(f"{out} holds demonstrations recorded with {before.versus(recording)}; "
                             f"give each noise level, layout spread, image scale, miss rate and "
                             "protocol its own --out")
    kept = _check_rerun(out, per_task, val_per_task, tasks) if manifest.is_file() else []
    _remove_temporaries(out, tasks)
    failures = _load_failures(out)
    good: dict[str, dict[int, str]] = {t: {} for t in tasks}
    for t in tasks:  # resume: keep sound files
        for path in sorted((out / t).glob("episode_*.hdf5")):
            seed = int(path.stem.split("_")[1])
            try:  # first: a file recorded otherwise (another image size, say) is refused, never deleted
                recorded = episode_recording(path)
            except (OSError, KeyError, ValueError):
                recorded = None  # unreadable: check_episode below says so, and it is recorded again
            if recorded is not None and recorded != recording:
                raise ValueError(f"{path} was recorded with {recorded.versus(recording)}; "
                                 "give demonstrations of another noise level, layout spread, image scale, miss rate or "
                                 "protocol their own --out")
            if check_episode(path):
                path.unlink()
                continue
            good[t][seed] = sha256(path)
    ctx = mp.get_context("spawn")
    pool = ctx.Pool(workers, initializer=_init_worker) if workers > 1 else None
    envs = EnvPool()  # the serial path's
    bar = progress_bar(per_task * len(tasks), "demos", unit="ep", disable=not progress)
    bar.update(sum(min(per_task, len(g)) for g in good.values()))
    try:
        next_seed = {t: 0 for t in tasks}
        while True:
            jobs = []
            for t in tasks:
                missing = per_task - len(good[t])
                while missing > 0 and next_seed[t] < DEMO.capacity:
                    seed = DEMO.seeds(t, 1, skip=next_seed[t])[0]
                    next_seed[t] += 1
                    if seed in good[t] or str(seed) in failures.get(t, {}):
                        continue
                    jobs.append(DemoJob(str(out), t, seed, recording))
                    missing -= 1
            if not jobs:
                short = [t for t in tasks if len(good[t]) < per_task]
                if short:  # every seed of the range tried
                    t = short[0]
                    raise ExpertFailedError(
                        f"{t}: the expert failed on {len(failures.get(t, {}))} of the task's {DEMO.capacity} "
                        f"demo seeds, so {per_task} successful episodes do not exist (failed seeds and "
                        f"their stages: {out / FAILURES}); ask for fewer with --per-task or, with --noise, "
                        f"a lower noise level")
                break
            if pool:
                results = pool.imap_unordered(_pool_run, jobs)
            else:
                results = (_run(job, envs) for job in jobs)
            for task, seed, ok, stages, digest in results:
                if ok:
                    good[task][seed] = digest
                    bar.update(1)
                else:
                    failures.setdefault(task, {})[str(seed)] = stages
                    _save_failures(out, failures)
    except BaseException:  # Ctrl-C or an error: stop the workers now, leave no temporary file
        if pool:
            pool.terminate()
            pool.join()
            pool = None
        _remove_temporaries(out, tasks)
        raise
    finally:
        bar.close()
        envs.close()
        if pool:
            pool.close()
            pool.join()
    entries = list(kept)  # the other tasks' episodes, as the manifest listed them
    for t in tasks:
        seeds = sorted(good[t])[:per_task]
        for extra in sorted(good[t])[per_task:]:
            (out / episode_path(t, extra)).unlink(missing_ok=True)
        for i, seed in enumerate(seeds):
            split = "val" if i >= per_task - val_per_task else "train"
            entries.append({"file": episode_path(t, seed), "sha256": good[t][seed], "task": t,
                            "seed": seed, "split": split, "length": C.EPISODE_STEPS})
    write_manifest(out, entries, recording)
    n_fail = {t: len(failures.get(t, {})) for t in tasks}
    return {"episodes": len(entries), "failures": n_fail, **asdict(recording), "out": str(out)}


def _check_rerun(out: Path, per_task: int, val_per_task: int, tasks: list[str]) -> list[dict]:
    """A rerun into a complete dataset extends it consistently or is refused.

    Every task of this run that the manifest already lists must keep its size and split (a
    larger --per-task would move an episode from the validation split to training); tasks the
    run leaves out keep their episodes. Returns the manifest's entries of those other tasks.

    Raises:
        ValueError: one line naming the task, what the dataset holds and what was asked.
    """
    from kitchen_sim.dataset import read_manifest

    episodes = read_manifest(out)["episodes"]
    for t in tasks:
        mine = [e for e in episodes if e.get("task") == t]
        if not mine:
            continue
        val = sum(e.get("split") == "val" for e in mine)
        if (len(mine), val) != (per_task, val_per_task):
            raise ValueError(f"{out} holds {len(mine)} episodes of {t} ({val} validation); this run asks for "
                             f"{per_task} ({val_per_task} validation), which would change its splits: give the "
                             f"dataset's --per-task {len(mine)} --val-per-task {val}, or a new --out")
    return [e for e in episodes if e.get("task") not in tasks]


def _load_failures(out: Path) -> dict:
    path = out / FAILURES
    return json.loads(path.read_text()) if path.exists() else {}


def _save_failures(out: Path, failures: dict) -> None:
    atomic_write_bytes(out / FAILURES, lambda tmp: tmp.write_text(json.dumps(failures, indent=1)))
