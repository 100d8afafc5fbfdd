"""The `mgu robustness` subcommand (trained rows under visual change) and the options it shares with `mgu occlusion`."""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.cli_args import MAX_WORKERS, dask_arg, folder_arg, positive_int, workers_int
from benchmarks.conditions import visual_condition_names
from mgu_policy.rows import TABLE_ROWS, VARIANT_NAMES


def add_robustness(sub: argparse._SubParsersAction) -> None:
    """Register `mgu robustness --runs RUNS --out PREFIX ...` on the `mgu` parser's subcommands."""
    s = sub.add_parser(
        "robustness", help="evaluate trained rows under visual change (camera pose, light, colours, distractors)",
        description="Score the trained runs of every requested row (training seeds 0..N-1 with --train-seeds N, "
                    "pooled) on the evaluation seeds, nominally (none) and "
                    "under each named visual condition; each condition is a pure function of the rollout seed, the "
                    "same for every model. Writes PREFIX.json, PREFIX.md (Wilson 95 % intervals) and PREFIX.png "
                    "(success against perturbation size).")
    add_scoring_options(s, visual_condition_names(), Path("results/robustness_suite"), "(none is always scored)")
    s.set_defaults(func=cmd_robustness)


def add_scoring_options(s: argparse.ArgumentParser, conditions: list[str], out: Path, note: str = "") -> None:
    """The options of a command that scores trained rows under conditions (`mgu occlusion`, `mgu robustness`)."""
    s.add_argument("--runs", type=Path, default=Path("runs/table1"), help="where the trained models live")
    s.add_argument("--variants", nargs="+", default=list(TABLE_ROWS), choices=VARIANT_NAMES,
                   help="default: the seven Table I rows")
    s.add_argument("--conditions", nargs="+", choices=conditions, metavar="NAME",
                   help=f"default: all of {', '.join(conditions)} {note}".rstrip())
    # upper bound: see kitchen_sim.seeds
    s.add_argument("--rollouts", type=positive_int, default=4, help="per task per condition (default 4)")
    s.add_argument("--train-seeds", type=positive_int, default=1,
                   help="score the runs of training seeds 0..N-1 of every row (RUNS/ROW_seedK), pooled (default 1)")
    s.add_argument("--workers", type=workers_int, default=2, help=f"processes, 1 to {MAX_WORKERS} (default 2)")
    s.add_argument("--cache", type=folder_arg, default=Path("runs/rollout_cache"),
                   help="finished rollouts, one file each under CACHE/<model fingerprint>/<condition>/; a rerun "
                        "(or an interrupted one) reuses them (default runs/rollout_cache)")
    s.add_argument("--dask", type=dask_arg, metavar="local|tcp://HOST:PORT",
                   help="do the rollouts as Dask tasks (a condition and task, at most 10 seeds each): `local` "
                        "starts one single-threaded worker per core on 127.0.0.1, tcp://HOST:PORT submits to a "
                        "running scheduler (workers share --runs and --cache); --workers is then unused. "
                        "A scheduler runs the pickled code it is sent, and its workers run ours: use only a "
                        "cluster you trust")
    s.add_argument("--out", type=Path, default=out, help=f"output prefix (default {out})")


def cmd_robustness(args: argparse.Namespace) -> int:
    from benchmarks.cli_common import _beside, _write_config
    from benchmarks.robustness import run_robustness

    code = run_robustness(args, args.command_line)
    _write_config(_beside(args.out, "config"), args)  # after: a refused command leaves the last record
    return code
