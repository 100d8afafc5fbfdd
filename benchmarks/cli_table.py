"""The `mgu table` and `mgu occlusion` subcommands: the Table I study and its occlusion scores."""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.cli_args import MAX_WORKERS, dask_arg, device_arg, folder_arg, nonneg_int, positive_int, workers_int
from benchmarks.cli_robustness import add_scoring_options
from benchmarks.conditions import condition_names
from benchmarks.plugin_cli import add_extra_options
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
    add_extra_options(s)
    s.set_defaults(func=cmd_table)

    s = sub.add_parser("occlusion", help="evaluate trained rows under blanked/occluded/noisy cameras")
    add_scoring_options(s, condition_names(), Path("results/occlusion"))
    s.add_argument("--cells", type=Path, metavar="CELLS",
                   help="pool the occlusion rollouts committed by `mgu table --occlusion-rollouts` in CELLS "
                        "(e.g. results/table1_cells) instead of rolling out the runs: no checkpoint needed")
    s.set_defaults(func=cmd_occlusion)


def cmd_table(args: argparse.Namespace) -> int:
    from benchmarks.cli_common import _beside, _write_config
    from benchmarks.plugin_cli import apply_step_timeout
    from benchmarks.table_run import run_table

    apply_step_timeout(args)
    _protocol_1_only(args.data)
    code = run_table(args, args.command_line)
    _write_config(_beside(args.out, "config"), args)  # after: a refused command leaves the last record
    return code


def _protocol_1_only(data) -> None:
    """`mgu table` scores protocol 1 only for now: a protocol 2 dataset is refused before any training."""
    from kitchen_sim.dataset import manifest_recording, read_manifest

    protocol = manifest_recording(read_manifest(data)).protocol if (data / "manifest.json").is_file() else 1
    if protocol != 1:
        raise ValueError(f"{data} holds protocol {protocol} episodes and `mgu table` scores protocol 1 only for now; "
                         f"train each row with `mgu train --data {data}` and score it with "
                         f"`mgu eval --run RUN --protocol {protocol}`")


def cmd_occlusion(args: argparse.Namespace) -> int:
    from benchmarks.cli_common import _beside, _write_config
    from benchmarks.occlusion import run_occlusion

    code = run_occlusion(args, args.command_line)
    _write_config(_beside(args.out, "config"), args)
    return code
