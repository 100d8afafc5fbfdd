"""The `mgu` options that bring a plug-in policy: `eval --policy/--policy-arg/--track`, `table --extra`."""

from __future__ import annotations

import argparse
import os
import re

from benchmarks.cli.args import key_texts, key_values
from benchmarks.protocol.floors import FLOOR_LABELS
from benchmarks.protocol.plugin import (
    DEFAULT_STEP_TIMEOUT_S,
    STEP_TIMEOUT_ENV,
    TARGET_FORM,
    check_interface,
    load_class,
    plugin_spec,
)
from benchmarks.protocol.rules import TRACKS

ROW_NAME = re.compile(r"[A-Za-z0-9_-]+")


def add_policy_options(parser: argparse.ArgumentParser, agents) -> None:
    """`--policy` into `mgu eval`'s group of agents, `--policy-arg` and `--track` beside it."""
    agents.add_argument("--policy", metavar="MODULE:CLASS", help=f"a plug-in policy, {TARGET_FORM}: a class with "
                        "reset(task) and act(observation) -> 5 floats (docs/benchmark_protocol.md)")
    parser.add_argument("--policy-arg", action="append", metavar="KEY=VALUE",
                        help="a keyword argument of the plug-in's constructor (repeatable; JSON values, else text)")
    parser.add_argument("--track", choices=list(TRACKS),
                        help="what the plug-in sees: vision (default) = the three images and the task; proprio = "
                             "the joint state too (its results are labelled proprio and compare only with each other)")
    add_step_timeout(parser)


def add_step_timeout(parser: argparse.ArgumentParser) -> None:
    """`--step-timeout SECONDS`: the per-call time limit of a plug-in's reset() and act()."""
    parser.add_argument("--step-timeout", type=_seconds, default=DEFAULT_STEP_TIMEOUT_S, metavar="SECONDS",
                        help=f"a plug-in call (reset or act) that runs longer ends its rollout as an error naming "
                             f"the step (default {DEFAULT_STEP_TIMEOUT_S:g}; 0: no limit)")


def apply_step_timeout(args: argparse.Namespace) -> None:
    """Hand `--step-timeout` to the rollout processes (they read it from the environment)."""
    os.environ[STEP_TIMEOUT_ENV] = repr(float(getattr(args, "step_timeout", DEFAULT_STEP_TIMEOUT_S)))


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not (value >= 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds >= 0, got {text}")
    return value


def eval_plugin_spec(args: argparse.Namespace) -> str | None:
    """The plug-in spec of `mgu eval`'s options, its class loaded and checked; None without --policy.

    Raises:
        ValueError: --policy-arg or --track without --policy, a malformed pair, or a plug-in
            that cannot be loaded (`benchmarks.protocol.plugin.PluginError`).
    """
    if args.policy is None:
        if args.policy_arg or args.track:
            raise ValueError("--policy-arg and --track go with --policy MODULE:CLASS; drop them to evaluate "
                             "--run, --exported, --expert or --random")
        return None
    kwargs = key_values(args.policy_arg, "--policy-arg", "KEY=VALUE", "data=data/kitchen")
    return checked_spec(args.policy, kwargs, args.track or "vision")


def checked_spec(target: str, kwargs: dict, track: str) -> str:
    """A plug-in's spec once its class is loaded and checked: a bad plug-in fails before any rollout."""
    check_interface(load_class(target), kwargs)
    return plugin_spec(target, kwargs, track)


def add_extra_options(parser: argparse.ArgumentParser) -> None:
    """`mgu table --extra NAME=MODULE:CLASS` and `--extra-arg NAME.KEY=VALUE`."""
    parser.add_argument("--extra", action="append", metavar="NAME=MODULE:CLASS",
                        help="an external policy as one more row called NAME (repeatable): a plug-in as in "
                             "`mgu eval --policy`, on the vision track, scored on the same seeds; rolled out on "
                             "this machine with --workers processes, also with --dask")
    parser.add_argument("--extra-arg", action="append", metavar="NAME.KEY=VALUE",
                        help="a constructor argument of the extra row NAME (repeatable; JSON values, else text)")
    add_step_timeout(parser)


def extra_specs(extra: list[str] | None, extra_arg: list[str] | None, variants: list[str]) -> dict[str, str]:
    """Row name -> plug-in spec (vision track) of every `--extra` row, each class loaded and checked.

    Raises:
        ValueError: a malformed pair, a name that is not letters, digits, `_` and `-`, a name of a
            built-in row, an argument of no extra row, or a plug-in that cannot be loaded.
    """
    targets = key_texts(extra, "--extra", "NAME=MODULE:CLASS", "floor=examples/mean_replay.py:MeanReplay")
    kwargs: dict[str, dict] = {name: {} for name in targets}
    for key, value in key_values(extra_arg, "--extra-arg", "NAME.KEY=VALUE", "floor.data=data/kitchen").items():
        name, dot, field = key.partition(".")
        if not dot or not field:
            raise ValueError(f"--extra-arg takes NAME.KEY=VALUE (e.g. floor.data=data/kitchen), got {key!r}")
        if name not in targets:
            raise ValueError(f"--extra-arg {key}: no --extra row is called {name!r} (rows: "
                             f"{', '.join(targets) or 'none'}); add --extra {name}=MODULE:CLASS")
        kwargs[name][field] = value
    for name in targets:
        if not ROW_NAME.fullmatch(name):
            raise ValueError(f"--extra {name}: a row name is letters, digits, '_' and '-'; rename it")
        if name in variants:
            raise ValueError(f"--extra {name}: that is a built-in row of --variants; call the external row otherwise")
        if name in FLOOR_LABELS:
            raise ValueError(f"--extra {name}: that is a reference row of every table ({FLOOR_LABELS[name]}); "
                             "call the external row otherwise")
    return {name: checked_spec(target, kwargs[name], "vision") for name, target in targets.items()}
