"""What every `mgu` subcommand shares: the invocation as a line, and its arguments recorded beside its output."""

from __future__ import annotations

import argparse
import json
import shlex
import time
from pathlib import Path

NOT_OPTIONS = ("func", "command_line")  # on the parsed arguments: the subcommand, the invocation


def command_line(argv: list[str]) -> str:
    """The invocation as a shell line, `mgu ...`, for the records beside every output."""
    return "mgu " + " ".join(shlex.quote(a) for a in argv)


def _write_config(path: Path, args: argparse.Namespace) -> None:
    """The subcommand's arguments as JSON beside its output."""
    path.parent.mkdir(parents=True, exist_ok=True)
    body = {k: v for k, v in vars(args).items() if k not in NOT_OPTIONS}
    record = {"command": args.command_line, "args": body,
              "time": time.strftime("%Y-%m-%dT%H:%M:%S")}
    path.write_text(json.dumps(record, indent=1, default=str))  # default: paths, also inside lists


def _beside(out: Path, label: str) -> Path:
    """`results/table1` -> `results/table1_<label>.json`: where a command's arguments go."""
    out = Path(out)
    return out.with_name(f"{out.stem if out.suffix else out.name}_{label}.json")
