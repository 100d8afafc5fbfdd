"""The `mgu convert` subcommand: a dataset of episode files in another library's format."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from benchmarks.cli.args import folder_arg
from benchmarks.cli.vocabulary import add_old_positional

FORMATS = ("lerobot",)  # LeRobotDataset v3.0 (lerobot >= 0.4)


def add_convert(sub: argparse._SubParsersAction) -> None:
    """Register `mgu convert DATA --to lerobot OUT [--video]` on the `mgu` parser's subcommands."""
    s = sub.add_parser("convert", help="write a dataset as a LeRobotDataset v3.0 (images lossless; --video: mp4)",
                       description="Convert the episode files of DATA (written by `mgu demos`, checked as by "
                                   "`mgu validate`) into a new folder OUT, complete or not at all.")
    s.add_argument("--data", type=Path, help="dataset folder written by `mgu demos` (required)")
    s.add_argument("--to", required=True, choices=FORMATS, help="target format: lerobot (LeRobotDataset v3.0)")
    s.add_argument("--out", type=folder_arg, help="new (or empty) folder for the converted dataset (required)")
    add_old_positional(s, "DATA", "--data", "data", required=True, type=Path)
    add_old_positional(s, "OUT", "--out", "out", required=True, type=folder_arg)
    s.add_argument("--video", action="store_true",
                   help="store each camera as one AV1 mp4 (LeRobot's encoding, lossy) instead of lossless PNG images")
    s.set_defaults(func=cmd_convert)


def cmd_convert(args: argparse.Namespace) -> int:
    from benchmarks.cli.common import beside, write_config
    from kitchen_sim.lerobot import convert

    summary = convert(args.data, args.out, video=args.video)
    write_config(beside(args.out, "config"), args)
    print(json.dumps(summary))
    return 0
