"""The `mgu robustness` subcommand: trained rows under visual change."""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.cli.common import add_scoring_options
from benchmarks.protocol.conditions import visual_condition_names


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


def cmd_robustness(args: argparse.Namespace) -> int:
    from benchmarks.cli.common import beside, scoring_request, write_config
    from benchmarks.study.robustness import run_robustness

    code = run_robustness(scoring_request(args), args.command_line)
    write_config(beside(args.out, "config"), args)  # after: a refused command leaves the last record
    return code
