"""What the `mgu` subcommands share: the invocation as a line, its arguments recorded beside its output, and
the options of the commands that score trained rows under conditions."""

from __future__ import annotations

import argparse
import json
import shlex
import time
from pathlib import Path

from benchmarks.cli.args import MAX_WORKERS, PROTOCOL_HELP, dask_arg, folder_arg, positive_int, protocol_arg, workers_int
from mgu_policy.rows import TABLE_ROWS, VARIANT_NAMES

NOT_OPTIONS = ("func", "command_line")  # on the parsed arguments: the subcommand, the invocation


def command_line(argv: list[str]) -> str:
    """The invocation as a shell line, `mgu ...`, for the records beside every output."""
    return "mgu " + " ".join(shlex.quote(a) for a in argv)


def write_config(path: Path, args: argparse.Namespace) -> None:
    """The subcommand's arguments as JSON beside its output."""
    path.parent.mkdir(parents=True, exist_ok=True)
    body = {k: v for k, v in vars(args).items() if k not in NOT_OPTIONS}
    record = {"command": args.command_line, "args": body,
              "time": time.strftime("%Y-%m-%dT%H:%M:%S")}
    path.write_text(json.dumps(record, indent=1, default=str))  # default: paths, also inside lists


def beside(out: Path, label: str) -> Path:
    """`results/table1` -> `results/table1_<label>.json`: where a command's arguments go."""
    out = Path(out)
    return out.with_name(f"{out.stem if out.suffix else out.name}_{label}.json")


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
    s.add_argument("--data", type=Path, help="the dataset the rows were trained on, whose mean demonstration the "
                   "blind floor row replays (default: the one the first scored run records)")
    s.add_argument("--no-floors", dest="floors", action="store_false",
                   help="leave out the reference rows (the blind floor and the scripted expert)")
    s.add_argument("--protocol", type=protocol_arg, default=1,
                   help=PROTOCOL_HELP + "; a run trained under the other protocol is refused")
    s.add_argument("--out", type=Path, default=out, help=f"output prefix (default {out})")


def scoring_request(args: argparse.Namespace):
    """The typed `ScoringRequest` of `mgu occlusion` or `mgu robustness`'s options."""
    import dataclasses

    from benchmarks.study.scoring import ScoringRequest

    fields = {f.name for f in dataclasses.fields(ScoringRequest)}
    return ScoringRequest(**{name: getattr(args, name) for name in fields if hasattr(args, name)})
