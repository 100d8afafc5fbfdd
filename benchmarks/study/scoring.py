"""Scoring trained rows under observation conditions, shared by `mgu occlusion` and `mgu robustness`.

Every trained run of the requested rows (or the rollouts `mgu table --occlusion-rollouts`
committed in its cells) and the two reference rows (`benchmarks.protocol.floors`) are rolled out
on the same evaluation seeds under every condition and pooled over the training seeds. A
requested row without a trained model is named on stderr with the command that trains it and
listed as missing in the results; no trained row at all is an error.
"""

from __future__ import annotations

import contextlib
import json
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

from benchmarks.figures.study import mean_gates
from benchmarks.protocol.floors import FLOOR_LABELS, floor_specs
from benchmarks.protocol.labels import protocol_version
from benchmarks.protocol.rollout import evaluate
from benchmarks.protocol.stats import summarise
from benchmarks.study.cells import committed_occlusion
from benchmarks.study.paper import ROW_LABELS
from benchmarks.study.run import run_dir
from kitchen_sim import constants as C


@dataclass
class ScoringRequest:
    """What `mgu occlusion` or `mgu robustness` is asked to score, in typed fields
    (`benchmarks.cli.common.scoring_request` makes one from the command line)."""

    runs: Path
    variants: list[str]
    out: Path
    cache: Path
    conditions: list[str] | None = None  # None: every condition of the command
    rollouts: int = 4  # per task and condition
    train_seeds: int = 1
    workers: int = 2
    dask: str | None = None
    cells: Path | None = None  # score the rollouts committed there instead of rolling out the runs
    data: Path | None = None  # the dataset the blind floor replays (None: the one the runs record)
    floors: bool = True
    protocol: int = 1


def train_command(variant: str, run: Path) -> str:
    """The command that trains `variant` into `run` (the dataset is the user's to give)."""
    return f"mgu train --data DATA --variant {variant} --out {shlex.quote(str(run))}"


def trained_runs(runs: Path, variants: list[str], command: str,
                 train_seeds: int = 1) -> tuple[dict[str, list[Path]], dict[str, list[Path]]]:
    """The runs of training seeds 0..train_seeds-1 of each row under `runs`: (trained, missing),
    each variant -> its run folders with (trained) and without (missing) a `best/` checkpoint.

    A run without a checkpoint is named on stderr, as `mgu COMMAND: ...`, with the command that
    trains it; a row is scored on the seeds it has.

    Raises:
        ValueError: none of the rows has a trained model.
    """
    trained: dict[str, list[Path]] = {}
    missing: dict[str, list[Path]] = {}
    for variant in variants:
        for seed in range(train_seeds):
            run = run_dir(runs, variant, seed)
            (trained if (run / "best").is_dir() else missing).setdefault(variant, []).append(run)
    for variant, folders in missing.items():
        for run in folders:
            print(f"mgu {command}: no trained {variant} model in {run} (no best/ checkpoint); train it "
                  f"with `{train_command(variant, run)}`", file=sys.stderr)
    if not trained:
        raise ValueError(f"none of the requested rows ({', '.join(variants)}) has a trained model "
                         f"under {runs}; train them first (`mgu table --data DATA --runs "
                         f"{runs}`, or the `mgu train` commands above), or point --runs at "
                         "their folder")
    return trained, missing


def score_rows(args: ScoringRequest, conditions: list[str], command: str, gates: dict | None = None,
               engine=None) -> tuple[dict[str, dict[str, dict]], dict[str, list[Path]]]:
    """Every trained run of `args.variants` (training seeds 0..`args.train_seeds`-1) under
    `args.runs` on `args.rollouts` seeds per task and condition, the seeds' rollouts pooled.

    When `gates` is given, it receives for every row whose rollouts record gate weights that vary
    (the MGU family and the uniform gate; not concatenation, whose fixed 1/3 per view is no gate)
    the mean weight per view under each condition (`study_figures.mean_gates`).
    The rollouts run on `engine` (`benchmarks.study.engine`, a local pool or a Dask cluster), by
    default this machine's pool of `args.workers` processes.

    Returns:
        (table, missing): variant -> condition -> overall summary of the pooled rollouts
        (`benchmarks.protocol.stats.summarise`) with `per_seed` (each training seed's success rate) and
        `train_seeds` (the seeds scored), and the runs without a trained model (variant ->
        run folders).

    Raises:
        ValueError: none of the requested rows has a trained model.
    """
    variants, train_seeds = list(dict.fromkeys(args.variants)), args.train_seeds
    protocol = args.protocol
    if args.cells:
        trained, missing = committed_cells(Path(args.cells), variants, command, train_seeds)
    else:
        trained, missing = trained_runs(args.runs, variants, command, train_seeds)
    table = {}
    for variant, folders in trained.items():
        if args.cells:
            per_run = [cell_rollouts(cell, args.rollouts, conditions) for cell in folders]
        elif engine is None:
            per_run = [evaluate(f"run:{run}", C.TASK_NAMES, args.rollouts, conditions, workers=args.workers,
                                cache=args.cache, protocol=protocol) for run in folders]
        else:
            per_run = [engine.evaluate(f"run:{run}", list(C.TASK_NAMES), args.rollouts, conditions, args.cache,
                                       protocol=protocol) for run in folders]
        results = [r for rs in per_run for r in rs]
        seeds = [int(run.name.rpartition("_seed")[2]) for run in folders]
        table[variant] = {}
        for c in conditions:
            summary = summarise([r for r in results if r["condition"] == c])["overall"]
            per_seed = [summarise([r for r in rs if r["condition"] == c])["overall"]["rate"] for rs in per_run]
            table[variant][c] = dict(summary, per_seed=per_seed, train_seeds=seeds)
        if gates is not None and any(r.get("gates") or r.get("gate_mean") for r in results):
            by_condition = {c: g.round(4).tolist() for c, g in mean_gates(results).items()}
            weights = [w for g in by_condition.values() for w in g]
            if max(weights) - min(weights) >= 1e-6:
                gates[variant] = by_condition
    for name, spec in floor_rows(args, trained, command).items():  # the reference rows, on the same seeds
        if engine is None:
            results = evaluate(spec, C.TASK_NAMES, args.rollouts, conditions, workers=args.workers, cache=args.cache,
                               protocol=protocol)
        else:
            results = engine.evaluate(spec, list(C.TASK_NAMES), args.rollouts, conditions, args.cache, protocol=protocol)
        table[name] = {c: dict(summarise([r for r in results if r["condition"] == c])["overall"], per_seed=[],
                               train_seeds=[], reference=True) for c in conditions}
    return table, missing


def floor_rows(args: ScoringRequest, trained: dict[str, list[Path]], command: str) -> dict[str, str]:
    """The reference rows' agent specs (`benchmarks.protocol.floors`), unless `--no-floors`: the
    blind floor replays `--data`, else the dataset the first scored run records it was trained
    on; without either it is left out, said on stderr."""
    if not args.floors:
        return {}
    protocol = args.protocol
    specs = floor_specs(Path(args.data), protocol) if args.data else None
    if specs is None:
        for run in (run for runs in trained.values() for run in runs):
            record = run / "train_command.json"
            data = json.loads(record.read_text()).get("args", {}).get("data") if record.is_file() else None
            if data and (Path(data) / "manifest.json").is_file():
                specs = floor_specs(Path(data), protocol)
                break
    if specs is None:
        print(f"mgu {command}: the blind floor row is left out: no run here records the dataset it was trained "
              "on; give it with --data DATA", file=sys.stderr)
        return {"expert": "expert"}
    return specs


def row_label(name: str) -> str:
    """How a row is named in a table: a Table I row's label, a reference row's, or its own name."""
    return FLOOR_LABELS.get(name) or ROW_LABELS.get(name, name)


def committed_cells(cells: Path, variants: list[str], command: str,
                    train_seeds: int) -> tuple[dict[str, list[Path]], dict[str, list[Path]]]:
    """As `trained_runs`, for the cells `mgu table --occlusion-rollouts` committed in `cells`: a
    (row, seed) is there when its cell folder holds occlusion rollouts.

    Raises:
        ValueError: none of the requested rows has a cell with occlusion rollouts.
    """
    found: dict[str, list[Path]] = {}
    missing: dict[str, list[Path]] = {}
    for variant in variants:
        for seed in range(train_seeds):
            cell = run_dir(cells, variant, seed)
            (found if committed_occlusion(cells, cell.name) is not None else missing).setdefault(variant, []).append(cell)
    for variant, folders in missing.items():
        for cell in folders:
            print(f"mgu {command}: no occlusion rollouts of {variant} in {cell}; make them with `mgu table ... "
                  f"--train-seeds {train_seeds} --occlusion-rollouts N --cells {shlex.quote(str(cells))}`",
                  file=sys.stderr)
    if not found:
        raise ValueError(f"none of the requested rows ({', '.join(variants)}) has a cell with occlusion "
                         f"rollouts in {cells}; run `mgu table --occlusion-rollouts N` first, or leave out "
                         "--cells to roll out the trained runs of --runs")
    return found, missing


def cell_rollouts(cell: Path, rollouts: int, conditions: list[str]) -> list[dict]:
    """The first `rollouts` committed occlusion rollouts per task of each of `conditions` in `cell`.

    Raises:
        ValueError: the cell holds fewer rollouts of a task and condition, or none of a condition.
    """
    committed = committed_occlusion(cell.parent, cell.name)
    picked = []
    for condition in conditions:
        for task in C.TASK_NAMES:
            these = [r for r in committed if r["condition"] == condition and r["task"] == task]
            if len(these) < rollouts:
                raise ValueError(f"{cell} holds {len(these)} occlusion rollout(s) of {task} under {condition}, "
                                 f"fewer than --rollouts {rollouts}: ask for at most {len(these)}, or redo "
                                 "the table with a larger --occlusion-rollouts")
            picked += sorted(these, key=lambda r: r["seed"])[:rollouts]
    return picked


def rollout_engine(args: ScoringRequest):
    """A context giving the Dask engine of `args.dask` (`benchmarks.study.engine.open_engine`), or None
    (this machine's process pool) when it is not set."""
    if not args.dask:
        return contextlib.nullcontext(None)
    from benchmarks.study.engine import open_engine

    return open_engine(args.dask, args.workers)


def scoring_record(command: str, args: ScoringRequest, conditions: list[str], table: dict, missing: dict) -> dict:
    """The JSON record of a `score_rows` table."""
    return {"command": command, "protocol_version": protocol_version(args.protocol), "track": "vision",
            "rollouts_per_task": args.rollouts, "conditions": conditions,
            "train_seeds": args.train_seeds, "rows": table,
            "missing": {variant: [str(run) for run in runs] for variant, runs in missing.items()}}


def cell(summary: dict) -> str:
    """`k/n [lo–hi]`: a summary with its Wilson 95 % interval in per cent, then each training
    seed's success rate when there are several (`per_seed`)."""
    text = f"{summary['k']}/{summary['n']} [{100 * summary['wilson95'][0]:.0f}–{100 * summary['wilson95'][1]:.0f}]"
    per_seed = summary.get("per_seed", [])
    if len(per_seed) > 1:
        text += " (seeds " + "/".join(f"{100 * r:.0f}" for r in per_seed) + " %)"
    return text


def missing_line(missing: dict, what: str = "no trained model") -> list[str]:
    """The table's closing line naming the rows without a trained model, or `what` they lack
    (none if there are none)."""
    if not missing:
        return []
    return [f"\nMissing ({what}): " + ", ".join(
        f"{ROW_LABELS.get(v, v)} (`{run}`)" for v, runs in missing.items() for run in runs)]
