"""Where `mgu table` does its work: in this process and its rollout pool, or on a Dask cluster.

Both engines run the same two steps on the same files, and the table is read from those files
the same way, so it is the same table:

    (row, seed) --train_row--> RUN/best --rollouts--> CACHE/<agent fingerprint>/none/<task>/<seed>.json
                                                          |
                                        evaluate() <------+  (everything cached: it only reads)

On Dask every training is one task, and every shard of its rollouts (the seeds of one task, at
most `SHARD_ROLLOUTS` of them) one more task that waits for it. When a worker dies mid-task the
task runs again on another (up to the scheduler's `distributed.scheduler.allowed-failures` times,
3 by default): a training resumes from `RUN/training_state` and takes over the run's lock (the
lock names the task), a shard skips the rollouts already cached. An exception raised by a task
(a refused run, a diverged loss) is not retried: it would only recur; it ends `mgu table`.
"""

from __future__ import annotations

import dataclasses
import os
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from kitchen_sim import render  # noqa: F401  (a worker unpickling a task chooses MUJOCO_GL first)

# isort: split

from benchmarks.protocol.rollout import RolloutWorker, evaluate, plan_rollouts
from benchmarks.study.cluster import (  # noqa: F401  (probe_scheduler: for the tests)
    ClusterError,
    check_workers,
    connect,
    local_cluster,
    local_workers,
    probe_scheduler,
)
from benchmarks.study.table import finished_run, train_row
from kitchen_sim import constants as C
from kitchen_sim.seeds import EVALUATION

SHARD_ROLLOUTS = 10  # rollouts per Dask task, at most


@dataclass(frozen=True)
class Training:
    """One (row, seed) of the table: the variant, its training seed, its run folder, its epochs."""

    variant: str
    seed: int
    run: Path
    epochs: int | None

    @property
    def name(self) -> str:
        return f"{self.variant}_seed{self.seed}"

    @property
    def spec(self) -> str:
        return f"run:{self.run}"


@dataclass(frozen=True)
class Study:
    """What every training and evaluation of one `mgu table` shares."""

    data: Path
    device: str
    selection_rollouts: int
    eval_every: int
    rollouts: int
    cache: Path
    tasks: tuple[str, ...] = C.TASK_NAMES
    keep: str = "best"  # the checkpoint evaluated: "best" (selected) or "final" (`train_row`)
    overrides: dict = dataclasses.field(default_factory=dict)  # `--set` config fields, for every row that has them
    occlusion_rollouts: int = 0  # per task and condition, scored after each training (`table_run`); 0: none
    protocol: int = 1  # the layouts every rollout is drawn under (`kitchen_sim.protocols`); the data's

    def overrides_for(self, variant: str) -> dict:
        """The `overrides` that are fields of `variant`'s config (an ACT field leaves the MGU rows alone)."""
        from mgu_policy.registry import config_class
        from mgu_policy.rows import get_variant

        fields = {f.name for f in dataclasses.fields(config_class(get_variant(variant).model))}
        return {k: v for k, v in self.overrides.items() if k in fields}

    def train(self, t: Training, progress: bool = True, attempt_of: str | None = None) -> float:
        """Train `t` into its run folder, or reuse the finished run there (`train_row`).

        Args:
            t: the training.
            progress: show training's progress bar.
            attempt_of: the Dask task this is an attempt of (`train_row`); None here.

        Returns:
            The seconds it took.
        """
        started = time.perf_counter()
        train_row(self.data, t.variant, t.run, t.epochs, t.seed, self.device, self.selection_rollouts,
                  self.eval_every, overrides=self.overrides_for(t.variant), progress=progress,
                  attempt_of=attempt_of, keep=self.keep)
        return time.perf_counter() - started


class LocalEngine:
    """The runs one after the other: each trained in this process, then rolled out in this
    machine's process pool (`workers` processes)."""

    def __init__(self, workers: int):
        self.workers = workers

    def run(self, study: Study, trainings: list[Training]) -> Iterator[tuple[Training, list[dict], dict]]:
        """Train and evaluate every training, in their order; yields (training, its rollouts in
        `evaluate`'s order, {"train_s", "eval_s"}) as each finishes."""
        for t in trainings:
            t_train = study.train(t)
            started = time.perf_counter()
            results = evaluate(t.spec, study.tasks, study.rollouts, workers=self.workers, cache=study.cache,
                               protocol=study.protocol)
            yield t, results, {"train_s": round(t_train), "eval_s": round(time.perf_counter() - started)}

    def evaluate(self, spec: str, tasks: list[str], rollouts: int, conditions: list[str], cache: Path,
                 protocol: int = 1) -> list[dict]:
        """`rollout.evaluate` in this machine's process pool."""
        return evaluate(spec, tasks, rollouts, conditions, workers=self.workers, cache=cache, protocol=protocol)


class DaskEngine:
    """Every training and every shard of rollouts a task for the cluster of `client`.

    Paths go to the workers made absolute: every worker must see the same files at the same
    place (one shared file system for the data, the runs and the cache). Timings are the seconds
    the tasks ran on their workers, the shards' added up.
    """

    def __init__(self, client):
        self.client = client

    def run(self, study: Study, trainings: list[Training]) -> Iterator[tuple[Training, list[dict], dict]]:
        """Submit the trainings in their order, each with its shards of rollouts, and no more cells
        (a training and its shards) at a time than the cluster has workers: a training is submitted
        only when a cell has finished, so a worker never starts a training while a finished one's
        rollouts wait (the scheduler may hold queued shards back), and each cell completes (and
        `mgu table` commits it) as soon as its own work is done.

        Yields:
            As `LocalEngine.run`, in the order the trainings' last shards finish.

        Raises:
            ClusterError: a task lost every worker it ran on, or the workers' files are not to
                be seen here. A task's own exception is raised as it is.
        """
        from distributed import KilledWorker, as_completed

        from kitchen_sim.progress import progress_bar

        study = dataclasses.replace(study, data=Path(study.data).absolute(), cache=Path(study.cache).absolute())
        tag = uuid.uuid4().hex[:8]  # one `mgu table`: its task keys differ from any other's
        pending = [(t, dataclasses.replace(t, run=Path(t.run).absolute())) for t in trainings]
        there, trained, shards, owner, left, done = dict(pending), {}, {}, {}, {}, as_completed()

        def submit_while_a_worker_is_free() -> None:
            while pending and sum(n > 0 for n in left.values()) < max(1, len(self.client.scheduler_info()["workers"])):
                t, at = pending.pop(0)
                key = f"mgu-train-{t.name}-{tag}"
                trained[t] = self.client.submit(train_task, study, at, key, key=key, priority=-len(trained))
                shards[t] = [self.client.submit(shard_task, study, at, task, seeds, trained[t], condition, priority=1,
                                                key=f"mgu-eval-{t.name}-{condition}-{task}-{i}-{tag}")
                             for task, condition, i, seeds in _shards(study)]
                owner.update({f.key: t for f in shards[t]})
                left[t] = len(shards[t])
                done.update(shards[t])  # a training's exception comes with its shards'

        submit_while_a_worker_is_free()
        bar = progress_bar(len(trainings) * len(list(_shards(study))), f"{len(trainings)} trainings on Dask",
                           unit="shard")
        try:
            for future in done:
                future.result()  # a task's exception is raised here
                bar.update()
                t = owner[future.key]
                left[t] -= 1
                if left[t] == 0:
                    submit_while_a_worker_is_free()
                    timings = {"train_s": round(trained[t].result()),
                               "eval_s": round(sum(f.result() for f in shards[t]))}
                    yield t, _read_results(study, there[t]), timings
        except KilledWorker as err:
            raise ClusterError(f"Dask task {err.task} lost all {err.allowed_failures + 1} workers it ran on (they "
                               "died under it); see their logs (out of memory?), then run the same command "
                               "again to resume") from err
        finally:
            bar.close()

    def evaluate(self, spec: str, tasks: list[str], rollouts: int, conditions: list[str], cache: Path,
                 protocol: int = 1) -> list[dict]:
        """`rollout.evaluate` with the uncached rollouts done on the cluster, one task per shard
        (a condition and a task, at most SHARD_ROLLOUTS seeds; ahead of queued trainings), then
        read from the cache.

        Raises:
            ClusterError: a shard lost every worker it ran on, or the workers' files are not to
                be seen here.
        """
        from distributed import KilledWorker, as_completed

        from kitchen_sim.progress import progress_bar

        kind, sep, path = spec.partition(":")
        if kind in ("run", "export") and sep:
            spec = f"{kind}:{Path(path).absolute()}"  # what a worker elsewhere can open
        cache = Path(cache).absolute()
        jobs, _ = plan_rollouts(spec, tasks, rollouts, conditions, cache, protocol=protocol)
        pieces: dict[tuple[str, str], list[list]] = {}
        for job in jobs:  # (spec, task, seed, condition, path[, protocol])
            piece = pieces.setdefault((job[3], job[1]), [[]])
            if len(piece[-1]) == SHARD_ROLLOUTS:
                piece.append([])
            piece[-1].append(job)
        tag = uuid.uuid4().hex[:8]
        futures = [self.client.submit(rollouts_task, shard, key=f"mgu-rollouts-{cond}-{task}-{i}-{tag}", priority=1)
                   for (cond, task), shards in pieces.items() for i, shard in enumerate(shards)]
        bar = progress_bar(len(futures), f"{len(jobs)} rollouts on Dask", unit="shard", disable=not futures)
        try:
            for future in as_completed(futures):
                future.result()
                bar.update()
        except KilledWorker as err:
            raise ClusterError(f"Dask task {err.task} lost all {err.allowed_failures + 1} workers it ran on; see "
                               "their logs (out of memory?), then run the same command again to resume") from err
        finally:
            bar.close()
        missing, _ = plan_rollouts(spec, tasks, rollouts, conditions, cache, protocol=protocol)
        if missing:
            raise ClusterError(f"the workers did {len(jobs)} rollouts, but {len(missing)} are missing from {cache} "
                               "here: --cache must be on a file system that this machine and every worker share")
        return evaluate(spec, tasks, rollouts, conditions, cache=cache, progress=False, protocol=protocol)


def rollouts_task(jobs: list[tuple]) -> int:
    """A Dask task: the rollout `jobs` of `rollout.plan_rollouts`, each written to its cache file
    (a retried task redoes only those not yet written). Returns how many it ran."""
    single_threaded()
    worker = RolloutWorker()
    done = 0
    try:
        for job in jobs:
            if not Path(job[4]).is_file():
                worker.run(job)
                done += 1
    finally:
        worker.close()
    return done


def train_task(study: Study, t: Training, attempt_of: str) -> float:
    """A Dask task: `study.train(t)` (`t.run` absolute) single-threaded, without a progress bar;
    `attempt_of`, the task's key, goes into the run's lock, which a later attempt takes over.
    Returns the seconds it took."""
    single_threaded()
    return study.train(t, progress=False, attempt_of=attempt_of)


def shard_task(study: Study, t: Training, task: str, seeds: list[int], _trained: float,
               condition: str = "none") -> float:
    """A Dask task: the rollouts of `task`'s evaluation `seeds` under `condition` by `t`'s checkpoint
    not yet in the cache, each written to its own file there, as `evaluate` would; `_trained`, the
    result of `t`'s training task, makes it wait for that. Returns the seconds it took."""
    started = time.perf_counter()
    jobs, _ = plan_rollouts(t.spec, [task], max(seeds) - EVALUATION.first(task) + 1, [condition], study.cache,
                            protocol=study.protocol)
    rollouts_task([job for job in jobs if job[2] in seeds])
    return time.perf_counter() - started


def single_threaded() -> None:
    """One thread for torch and for Mesa's renderer: a worker is one core's share of a machine."""
    import torch

    os.environ.setdefault("LP_NUM_THREADS", "1")  # read when this process makes its first GL context
    torch.set_num_threads(1)


def _shards(study: Study) -> Iterator[tuple[str, str, int, list[int]]]:
    """(task, condition, index, seeds): each task's evaluation seeds in pieces of at most
    SHARD_ROLLOUTS, `study.rollouts` of them, and with `study.occlusion_rollouts` that many under
    every occlusion condition too (`table_cells.occlusion_conditions`; "none" is the evaluation's)."""
    from benchmarks.study import cells as table_cells

    wanted = {"none": max(study.rollouts, study.occlusion_rollouts)}
    if study.occlusion_rollouts:
        wanted.update({c: study.occlusion_rollouts for c in table_cells.occlusion_conditions() if c != "none"})
    for condition, rollouts in wanted.items():
        for task in study.tasks:
            seeds = EVALUATION.seeds(task, rollouts)
            for i in range(0, len(seeds), SHARD_ROLLOUTS):
                yield task, condition, i // SHARD_ROLLOUTS, seeds[i:i + SHARD_ROLLOUTS]


def _read_results(study: Study, t: Training) -> list[dict]:
    """`t`'s rollouts, read from the cache as `evaluate` reads them; an error if the workers'
    files are not to be seen here (no shared file system)."""
    if finished_run(t.run) is None:
        raise ClusterError(f"the workers trained {t.name}, but {t.run} holds no finished run here: --runs "
                           "must be on a file system that this machine and every worker share")
    missing, _ = plan_rollouts(t.spec, study.tasks, study.rollouts, cache=study.cache, protocol=study.protocol)
    if missing:
        raise ClusterError(f"the workers rolled out {t.name}, but {len(missing)} rollout(s) are missing from "
                           f"{study.cache} here: --cache must be on a file system that this machine and every "
                           "worker share")
    return evaluate(t.spec, study.tasks, study.rollouts, cache=study.cache, progress=False, protocol=study.protocol)


@contextmanager
def open_engine(dask: str | None, workers: int) -> Iterator[LocalEngine | DaskEngine]:
    """The engine of `mgu table`, open while the block runs.

    Args:
        dask: None for this machine's process pool; "local" starts a `LocalCluster` on
            127.0.0.1, one single-threaded worker process per core (`local_workers`), its HTTP
            servers (the dashboard, where bokeh is installed) on 127.0.0.1 too; tcp://HOST:PORT
            connects to a running scheduler.
        workers: rollout processes of the local engine.

    Yields:
        A `LocalEngine` or a `DaskEngine`.

    Raises:
        ClusterError: Dask is not installed, no scheduler answers within CONNECT_TIMEOUT_S
            seconds, or a worker cannot import this project or runs other code.
    """
    if dask is None:
        yield LocalEngine(workers)
        return
    if dask == "local":
        with local_cluster(local_workers()) as client:
            check_workers(client, "the local cluster")
            yield DaskEngine(client)
        return
    with connect(dask) as client:
        check_workers(client, dask)
        yield DaskEngine(client)
