"""The orchestration behind `mgu table`: train every row (K seeds), evaluate, write the table.

The work runs on an engine (`benchmarks.study.engine`): this machine's process pool, or a Dask cluster
with `--dask`; either way the table is assembled from the same run folders and rollout cache.
Each finished (row, seed) is committed as a cell (`benchmarks.study.cells`); a later run reuses
the cells made by the same recipe on data of the same recipe, on any machine, and does only the rest.
External policies (`--extra`, plug-ins on the vision track) and the two reference rows (the
blind floor and the expert, `benchmarks.protocol.floors`) are rolled out first, on this machine,
on the same seeds into the same cache, and join the table as rows of their own.
"""

from __future__ import annotations

import dataclasses
import time
from itertools import chain
from pathlib import Path

from benchmarks.perf.simulator import machine
from benchmarks.protocol.agents import agent_fingerprint
from benchmarks.protocol.floors import floor_specs
from benchmarks.protocol.labels import protocol_version
from benchmarks.protocol.rollout import evaluate
from benchmarks.protocol.stats import summarise
from benchmarks.study.cells import cell_dir, check_no_other_cells, commit, occlusion_conditions, reuse
from benchmarks.study.engine import Study, Training, open_engine
from benchmarks.study.floor_cells import commit_floor, reused_floor
from benchmarks.study.table import row_summary, write_table
from kitchen_sim.lock import folder_lock


@dataclasses.dataclass
class TableRequest:
    """What `mgu table` is asked to do, in typed fields (`benchmarks.cli.table.table_request` makes
    one from the command line): where the data, runs and results are, which rows and how many
    trainings and rollouts, and how the work runs."""

    data: Path
    out: Path
    runs: Path
    variants: list[str]
    cache: Path
    rollouts: int = 10
    train_seeds: int = 1
    epochs: int | None = None  # of every MGU-family row (None: the variant's default)
    act_epochs: int | None = None  # of the act row (None: `epochs`)
    selection_rollouts: int = 2
    eval_every: int = 25
    keep: str = "final"
    workers: int = 2
    device: str = "cpu"
    dask: str | None = None  # "local", "tcp://HOST:PORT", or None: this machine's process pool
    cells: Path | None = None  # None: OUT_cells beside the table
    occlusion_rollouts: int = 0
    overrides: dict = dataclasses.field(default_factory=dict)  # config fields, checked (`--set`)
    extras: dict[str, str] = dataclasses.field(default_factory=dict)  # row name -> plug-in spec, checked
    floors: bool = True  # the reference rows: blind floor and expert (`benchmarks.protocol.floors`)
    protocol: int = 1  # the layouts (`kitchen_sim.protocols`): must be the data's


def run_dir(runs: Path, variant: str, seed: int) -> Path:
    return Path(runs) / f"{variant}_seed{seed}"


def run_table(request: TableRequest, command: str) -> int:
    """Train (or reuse) every requested row's seeds, score them and write the table after each row."""
    variants = list(dict.fromkeys(request.variants))  # a row named twice is one row
    cells = cells_folder(request)
    with open_engine(request.dask, request.workers) as engine, \
            folder_lock(request.runs, f"mgu table --runs {request.runs}"), \
            folder_lock(cells, f"mgu table --cells {cells}"):  # one writer of a cells folder: one row's weights
        return _run_table(request, command, engine, variants, cells)


def _run_table(request: TableRequest, command: str, engine, variants: list[str], cells: Path) -> int:
    started = time.perf_counter()
    study = Study(request.data, request.device, request.selection_rollouts, request.eval_every, request.rollouts, request.cache,
                  keep=request.keep, overrides=request.overrides, occlusion_rollouts=request.occlusion_rollouts,
                  protocol=request.protocol)
    # seed 0 of every row first: a study cut short still has every row
    trainings = [Training(variant, seed, run_dir(request.runs, variant, seed), _epochs(request, variant))
                 for seed in range(request.train_seeds) for variant in variants]
    check_no_other_cells(cells, study, trainings)
    external = {name: external_row(spec, study, request.workers) for name, spec in request.extras.items()}
    if request.floors:  # read every learned row against both
        external.update({name: floor_row(name, spec, study, request.workers, cells)
                         for name, spec in floor_specs(request.data, request.protocol).items()})
    committed = {t: reuse(cells, study, t) for t in trainings}
    to_run = [t for t in trainings if committed[t] is None]
    finished = [(t, committed[t][0], {"reused": str(cell_dir(cells, t))}) for t in trainings if committed[t]]
    fingerprints = {t: committed[t][1] for t in trainings if committed[t]}
    per_seed, timings = {}, {}
    for done, results, timing in chain(finished, engine.run(study, to_run)):
        if "reused" not in timing:
            occluded = occlusion_rollouts(engine, study, done, timing)
            fingerprints[done] = commit(cells, study, done, results, occluded)["fingerprint"]
        per_seed[done], timings[done.name] = summarise(results), timing
        if any(t not in per_seed for t in trainings if t.variant == done.variant):
            continue
        rows = {v: dict(row_summary([per_seed[t] for t in trainings if t.variant == v]),
                        fingerprints=[fingerprints[t] for t in trainings if t.variant == v])
                for v in variants if all(t in per_seed for t in trainings if t.variant == v)}
        rows.update(external)
        meta = {"protocol_version": protocol_version(request.protocol), "track": "vision",
                "rollouts_per_task": request.rollouts, "train_seeds": request.train_seeds,
                "epochs": request.epochs or "variant default",
                "act_epochs": request.act_epochs or request.epochs or "variant default",
                "machine": machine().get("cpu_model", "?"),
                "wall_clock_s": round(time.perf_counter() - started),
                "timings_s": {t.name: timings[t.name] for t in trainings if t.name in timings}}
        write_table(rows, Path(request.out), command, meta)  # after every row: partial results survive
    print(Path(request.out).with_suffix(".md").read_text())
    return 0


def occlusion_rollouts(engine, study: Study, training: Training, timing: dict) -> list[dict] | None:
    """With `--occlusion-rollouts N`: `training`'s rollouts under every observation condition (N
    per task and condition; those of "none" are its first evaluation rollouts, from the cache),
    their seconds added to `timing`; else None. The local engine rolls them out here, while the
    checkpoint is at hand; the Dask engine did them already as shards of the cell, so this reads them."""
    if not study.occlusion_rollouts:
        return None
    started = time.perf_counter()
    results = engine.evaluate(training.spec, list(study.tasks), study.occlusion_rollouts, occlusion_conditions(),
                              study.cache, protocol=study.protocol)
    timing["occlusion_s"] = round(time.perf_counter() - started)
    return results


def cells_folder(request: TableRequest) -> Path:
    """Where the finished (row, seed) cells go: `cells`, else OUT_cells beside the table."""
    given = request.cells
    return Path(given) if given else Path(request.out).with_name(Path(request.out).name + "_cells")


def external_row(spec: str, study: Study, workers: int) -> dict:
    """The table row of plug-in `spec`: its rollouts on the study's tasks and seeds, summarised as
    a built-in row of one training seed is, with its agent spec and fingerprint."""
    results = evaluate(spec, study.tasks, study.rollouts, workers=workers, cache=study.cache, protocol=study.protocol)
    return dict(row_summary([summarise(results)]), fingerprints=[agent_fingerprint(spec)], agent=spec,
                external=True)


def floor_row(name: str, spec: str, study: Study, workers: int, cells: Path) -> dict:
    """A reference row (`benchmarks.protocol.floors`): its committed rollouts when the cells hold
    them, else rolled out now and committed; summarised as an external row is."""
    results = reused_floor(cells, study, name)
    if results is None:
        results = evaluate(spec, study.tasks, study.rollouts, workers=workers, cache=study.cache,
                           protocol=study.protocol)
        commit_floor(cells, study, name, spec, results)
    return dict(row_summary([summarise(results)]), fingerprints=[agent_fingerprint(spec)], agent=spec,
                external=False, reference=True)


def _epochs(request: TableRequest, variant: str) -> int | None:
    """The epochs of `variant`'s row: --act-epochs (else --epochs) for act, --epochs for the rest."""
    return (request.act_epochs or request.epochs) if variant == "act" else request.epochs
