"""One CLI vocabulary, and the old spellings that keep working for now with a one-line notice.

The words: `--data` a dataset a command reads, `--run` one run folder, `--runs` a parent of runs,
`--out` what a command writes, `--seed` a training seed, `--rollout-seed` an episode's seed,
`--copy-seed` the seed of `mgu rerender`'s draws, `--exported` an `mgu export` folder. An old
spelling stores into the new one's place and prints `mgu CMD: note: OLD is now NEW; ...` on stderr.
"""

from __future__ import annotations

import argparse
import sys


def notice(prog: str, old: str, new: str) -> None:
    print(f"{prog}: note: {old} is now {new}; the old spelling works for now and goes in a later release",
          file=sys.stderr)


class OldSpelling(argparse.Action):
    """An option's old name: stores into the new option's `dest` and prints the notice."""

    def __init__(self, option_strings, dest, new: str, **kwargs):
        super().__init__(option_strings, dest, **kwargs)
        self.new = new

    def __call__(self, parser, namespace, values, option_string=None):
        notice(parser.prog, option_string, self.new)
        setattr(namespace, self.dest, values)


def add_old_option(container, old: str, new: str, dest: str, **kwargs) -> None:
    """`old` as a hidden alias of the option `new` (same `dest`, type and nargs as given)."""
    container.add_argument(old, dest=dest, action=OldSpelling, new=new, help=argparse.SUPPRESS, **kwargs)


def add_old_positional(parser: argparse.ArgumentParser, metavar: str, new: str, dest: str, required: bool,
                       **kwargs) -> None:
    """A positional argument that the option `new` replaces: still accepted (with the notice), and
    `new` (or it) required when `required`; `resolve_old_positionals` does the checks after parsing."""
    legacy = f"old_{dest}"
    parser.add_argument(legacy, nargs="?", metavar=metavar, help=argparse.SUPPRESS, **kwargs)
    renames = parser.get_default("_old_positionals") or []
    parser.set_defaults(_old_positionals=[*renames, (legacy, dest, new, metavar, required)], _parser=parser)


def parse(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    """`parser.parse_args(argv)`, with the old positionals moved to their options.

    argparse takes all of a subcommand's optional positionals at the first one it meets, so in the
    old `mgu convert DATA --to lerobot OUT` the OUT after the option is left over: the old
    positionals not yet filled take the left-over words in order.
    """
    args, extras = parser.parse_known_args(argv)
    for legacy, *_ in getattr(args, "_old_positionals", []) or []:
        if getattr(args, legacy) is None and extras and not extras[0].startswith("-"):
            action = next(a for a in args._parser._actions if a.dest == legacy)
            try:
                setattr(args, legacy, action.type(extras.pop(0)) if action.type else extras.pop(0))
            except argparse.ArgumentTypeError as err:
                args._parser.error(f"argument {action.metavar}: {err}")
    if extras:
        parser.error(f"unrecognized arguments: {' '.join(extras)}")
    return resolve_old_positionals(args)


def resolve_old_positionals(args: argparse.Namespace) -> argparse.Namespace:
    """Move the old positionals' values to their options; one error line for both or neither."""
    parser = getattr(args, "_parser", None)
    for legacy, dest, new, metavar, required in getattr(args, "_old_positionals", []) or []:
        value = getattr(args, legacy)
        delattr(args, legacy)
        if value is not None:
            if getattr(args, dest) is not None:
                parser.error(f"give {new} once: both {new} and the old positional {metavar} are given")
            notice(parser.prog, f"the positional {metavar}", f"{new} {metavar}")
            setattr(args, dest, value)
        if required and getattr(args, dest) is None:
            parser.error(f"the following arguments are required: {new}")
    for name in ("_old_positionals", "_parser"):
        if hasattr(args, name):
            delattr(args, name)
    return args
