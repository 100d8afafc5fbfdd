"""The `mgu table` and `mgu occlusion` subcommands: the Table I study and its occlusion scores."""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.cli.args import (
    MAX_WORKERS,
    PROTOCOL_HELP,
    dask_arg,
    device_arg,
    folder_arg,
    nonneg_int,
    positive_int,
    protocol_arg,
    workers_int,
)
from benchmarks.cli.common import add_scoring_options
from benchmarks.cli.plugin import add_extra_options
from benchmarks.protocol.conditions import condition_names
from mgu_policy.rows import KEEP_RULES, TABLE_ROWS, VARIANT_NAMES


def add_table(sub: argparse._SubParsersAction) -> None:
    """Register `mgu table` and `mgu occlusion` on the `mgu` parser's subcommands."""
    s = sub.add_parser("table", help="train + evaluate the Table I rows, write results/table1.{md,csv,json}")
    s.add_argument("--data", type=Path, required=True)
    s.add_argument("--out", type=Path, default=Path("results/table1"), help="output prefix")
    s.add_argument("--runs", type=folder_arg, default=Path("runs/table1"), help="where the trained models live")
    s.add_argument("--variants", nargs="+", default=list(TABLE_ROWS), choices=VARIANT_NAMES,
                   help="default: the seven Table I rows")
    # upper bound: see kitchen_sim.seeds
    s.add_argument("--rollouts", type=positive_int, default=10, help="per task per model (default 10)")
    s.add_argument("--train-seeds", type=positive_int, default=1,
                   help="models trained per row (default 1); seed 0 of every row first, then seed 1, ...")
    s.add_argument("--epochs", type=positive_int, help="override the epochs of every MGU-family row")
    s.add_argument("--act-epochs", type=positive_int, help="override the epochs of the act row (default: --epochs)")
    # upper bound: see kitchen_sim.seeds
    s.add_argument("--selection-rollouts", type=nonneg_int, default=2, help="as in `mgu train` (default 2)")
    s.add_argument("--eval-every", type=positive_int, default=25, help="as in `mgu train` (default 25)")
    s.add_argument("--keep", choices=KEEP_RULES, default="final", help="as in `mgu train` (default final)")
    s.add_argument("--set", action="append", metavar="FIELD=VALUE",
                   help="a config field for every requested row that has it, e.g. --set lr_schedule=cosine (repeatable)")
    s.add_argument("--occlusion-rollouts", type=nonneg_int, default=0, metavar="N",
                   help="after each training, also N rollouts per task under every observation condition of "
                        "`mgu occlusion`, committed in its cell (`mgu occlusion --cells` reads them; default 0: none)")
    s.add_argument("--cells", type=folder_arg, help="where each finished (row, seed) keeps its results, to commit; "
                   "a later run reuses those made by the same recipe on the same data (default: OUT_cells)")
    s.add_argument("--workers", type=workers_int, default=2, help=f"processes, 1 to {MAX_WORKERS} (default 2)")
    s.add_argument("--device", type=device_arg, default="cpu", help="cpu (default), cuda or cuda:N")
    s.add_argument("--cache", type=folder_arg, default=Path("runs/rollout_cache"))
    s.add_argument("--dask", type=dask_arg, metavar="local|tcp://HOST:PORT",
                   help="run every training and shard of rollouts as a Dask task: `local` starts one "
                        "single-threaded worker per core on 127.0.0.1, tcp://HOST:PORT submits to a running "
                        "scheduler (workers share --data, --runs and --cache); --workers is then unused. "
                        "A scheduler runs the pickled code it is sent, and its workers run ours: use only a "
                        "cluster you trust")
    s.add_argument("--protocol", type=protocol_arg, default=1, help=PROTOCOL_HELP + "; the data's must match")
    s.add_argument("--no-floors", dest="floors", action="store_false",
                   help="leave out the two reference rows every table has: the blind floor (each task's mean "
                        "training demonstration replayed without looking) and the scripted expert")
    add_extra_options(s)
    s.set_defaults(func=cmd_table)

    s = sub.add_parser("occlusion", help="evaluate trained rows under blanked/occluded/noisy cameras")
    add_scoring_options(s, condition_names(), Path("results/occlusion"))
    s.add_argument("--cells", type=Path, metavar="CELLS",
                   help="pool the occlusion rollouts committed by `mgu table --occlusion-rollouts` in CELLS "
                        "(e.g. results/table1_cells) instead of rolling out the runs: no checkpoint needed")
    s.set_defaults(func=cmd_occlusion)


def cmd_table(args: argparse.Namespace) -> int:
    from benchmarks.cli.common import beside, write_config
    from benchmarks.cli.plugin import apply_step_timeout
    from benchmarks.study.run import run_table

    apply_step_timeout(args)
    request = table_request(args)  # --extra and --set checked before anything trains
    from benchmarks.protocol.floors import check_data_protocol

    check_data_protocol(args.data, request.protocol)
    code = run_table(request, args.command_line)
    write_config(beside(args.out, "config"), args)  # after: a refused command leaves the last record
    return code


def table_request(args: argparse.Namespace):
    """The typed `TableRequest` of `mgu table`'s options, its `--extra` rows and `--set` fields checked.

    Raises:
        ValueError: a bad `--extra`/`--extra-arg` (see `extra_specs`) or `--set` (see `table_overrides`).
    """
    from benchmarks.cli.plugin import extra_specs
    from benchmarks.study.run import TableRequest

    variants = list(dict.fromkeys(args.variants))
    extras = extra_specs(getattr(args, "extra", None), getattr(args, "extra_arg", None), variants)
    overrides = table_overrides(getattr(args, "set", None), variants)
    return TableRequest(
        data=args.data, out=args.out, runs=args.runs, variants=variants, cache=args.cache, rollouts=args.rollouts,
        train_seeds=args.train_seeds, epochs=args.epochs, act_epochs=args.act_epochs,
        selection_rollouts=args.selection_rollouts, eval_every=args.eval_every, keep=args.keep, workers=args.workers,
        device=args.device, dask=args.dask, cells=getattr(args, "cells", None),
        occlusion_rollouts=getattr(args, "occlusion_rollouts", 0) or 0, overrides=overrides, extras=extras,
        floors=getattr(args, "floors", True), protocol=getattr(args, "protocol", 1))


def table_overrides(pairs: list[str] | None, variants: list[str]) -> dict:
    """`mgu table --set FIELD=VALUE ...`: each field applies to every requested row whose config
    has it (`Study.overrides_for`) and must be a field of at least one of them.

    Raises:
        ValueError: a field no requested row has, or a value of the wrong kind.
    """
    import dataclasses

    from benchmarks.cli.args import key_values, named_values
    from mgu_policy.config_types import check_field_types
    from mgu_policy.registry import config_class
    from mgu_policy.rows import get_variant

    fields = named_values(key_values(pairs, "--set", "FIELD=VALUE", "lr_schedule=cosine"))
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


def cmd_occlusion(args: argparse.Namespace) -> int:
    from benchmarks.cli.common import beside, scoring_request, write_config
    from benchmarks.study.occlusion import run_occlusion

    code = run_occlusion(scoring_request(args), args.command_line)
    write_config(beside(args.out, "config"), args)
    return code
