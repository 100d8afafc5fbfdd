"""The orchestration behind `mgu table`: train every row (K seeds), evaluate, write the table.

The work runs on an engine (`benchmarks.engine`): this machine's process pool, or a Dask cluster
with `--dask`; either way the table is assembled from the same run folders and rollout cache.
Each finished (row, seed) is committed as a cell (`benchmarks.table_cells`); a later run reuses
the cells made by the same recipe on data of the same recipe, on any machine, and does only the rest.
External policies (`--extra`, plug-ins on the vision track) are rolled out first, on this
machine, on the same seeds into the same cache, and join the table as rows of their own.
"""

from __future__ import annotations

import dataclasses
import time
from itertools import chain
from pathlib import Path

from benchmarks.agents import agent_fingerprint
from benchmarks.engine import Study, Training, open_engine
from benchmarks.perf_env import machine
from benchmarks.plugin_cli import extra_specs
from benchmarks.protocol import PROTOCOL_VERSION
from benchmarks.rollout import evaluate
from benchmarks.stats import summarise
from benchmarks.table import row_summary, write_table
from benchmarks.table_cells import cell_dir, check_no_other_cells, commit, occlusion_conditions, reuse
from kitchen_sim.lock import folder_lock


def run_dir(runs: Path, variant: str, seed: int) -> Path:
    return Path(runs) / f"{variant}_seed{seed}"


def run_table(args, command: str) -> int:
    variants = list(dict.fromkeys(args.variants))  # a row named twice is one row
    extras = extra_specs(getattr(args, "extra", None), getattr(args, "extra_arg", None), variants)  # checked first
    overrides = table_overrides(getattr(args, "set", None), variants)
    cells = cells_folder(args)
    with open_engine(args.dask, args.workers) as engine, folder_lock(args.runs, f"mgu table --runs {args.runs}"), \
            folder_lock(cells, f"mgu table --cells {cells}"):  # one writer of a cells folder: one row's weights
        return _run_table(args, command, engine, variants, extras, overrides, cells)


def table_overrides(pairs: list[str] | None, variants: list[str]) -> dict:
    """`mgu table --set FIELD=VALUE ...`: each field applies to every requested row whose config
    has it (`Study.overrides_for`) and must be a field of at least one of them.

    Raises:
        ValueError: a field no requested row has, or a value of the wrong kind.
    """
    from benchmarks.cli_args import key_values
    from mgu_policy.config_types import check_field_types
    from mgu_policy.registry import config_class
    from mgu_policy.rows import get_variant

    fields = key_values(pairs, "--set", "FIELD=VALUE", "lr_schedule=cosine")
    for key, value in fields.items():
        classes = {config_class(get_variant(v).model) for v in variants}
        having = [c for c in classes if key in {f.name for f in dataclasses.fields(c)}]
        if not having:
            raise ValueError(f"--set {key}: no requested row ({', '.join(variants)}) has a config field {key!r}")
        for cls in having:
            try:
                check_field_types(cls, {key: value})
            except ValueError as err:
                raise ValueError(f'--set {err}; values are JSON: 20, 0.5, true, "text", [1, 2]') from err
    return fields


def _run_table(args, command: str, engine, variants: list[str], extras: dict[str, str], overrides: dict,
               cells: Path) -> int:
    started = time.perf_counter()
    study = Study(args.data, args.device, args.selection_rollouts, args.eval_every, args.rollouts, args.cache,
                  keep=args.keep, overrides=overrides, occlusion_rollouts=getattr(args, "occlusion_rollouts", 0) or 0)
    # seed 0 of every row first: a study cut short still has every row
    trainings = [Training(variant, seed, run_dir(args.runs, variant, seed), _epochs(args, variant))
                 for seed in range(args.train_seeds) for variant in variants]
    check_no_other_cells(cells, study, trainings)
    external = {name: external_row(spec, study, args.workers) for name, spec in extras.items()}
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
        meta = {"protocol_version": PROTOCOL_VERSION, "track": "vision",
                "rollouts_per_task": args.rollouts, "train_seeds": args.train_seeds,
                "epochs": args.epochs or "variant default",
                "act_epochs": args.act_epochs or args.epochs or "variant default",
                "machine": machine().get("cpu_model", "?"),
                "wall_clock_s": round(time.perf_counter() - started),
                "timings_s": {t.name: timings[t.name] for t in trainings if t.name in timings}}
        write_table(rows, Path(args.out), command, meta)  # after every row: partial results survive
    print(Path(args.out).with_suffix(".md").read_text())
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
                              study.cache)
    timing["occlusion_s"] = round(time.perf_counter() - started)
    return results


def cells_folder(args) -> Path:
    """Where the finished (row, seed) cells go: --cells, else OUT_cells beside the table."""
    given = getattr(args, "cells", None)
    return Path(given) if given else Path(args.out).with_name(Path(args.out).name + "_cells")


def external_row(spec: str, study: Study, workers: int) -> dict:
    """The table row of plug-in `spec`: its rollouts on the study's tasks and seeds, summarised as
    a built-in row of one training seed is, with its agent spec and fingerprint."""
    results = evaluate(spec, study.tasks, study.rollouts, workers=workers, cache=study.cache)
    return dict(row_summary([summarise(results)]), fingerprints=[agent_fingerprint(spec)], agent=spec,
                external=True)


def _epochs(args, variant: str) -> int | None:
    """The epochs of `variant`'s row: --act-epochs (else --epochs) for act, --epochs for the rest."""
    return (args.act_epochs or args.epochs) if variant == "act" else args.epochs
