"""A sweep of bad values over every typed option of every `mgu` subcommand (#35's goal): each is
refused when the command line is read, in one `mgu CMD: error:` line naming the option, exit 2,
never a traceback and never silently accepted. The cases come from the parser itself, so a new
option is swept as soon as it exists."""

from __future__ import annotations

import argparse

import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli.main import build_parser
from tests.benchmarks.test_cli_errors import run_cli

NUMBERS = ("abc", "nan", "inf", "-inf", "1e999", "", "0x10")  # not a number any option accepts
CHOICES = ("bogus", "")
PATHS = ("",)  # an empty path names no file
BY_TYPE = {"device_arg": ("tpu", "cuda:x", ""), "dask_arg": ("http://127.0.0.1:1", "tcp://", "")}
UNSWEPT = (None, "Path")  # plain paths are read later; the suite's file tests cover them


def _values(action: argparse.Action) -> tuple[str, ...]:
    kind = getattr(action.type, "__name__", None)
    if action.choices is not None:
        return CHOICES
    if kind in BY_TYPE:
        return BY_TYPE[kind]
    if kind in ("folder_arg", "file_arg"):
        return PATHS
    if kind in UNSWEPT:
        return ()
    return NUMBERS


def _cases() -> list[tuple[str, str, str]]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return [(command, action.option_strings[-1], value)
            for command, subparser in sub.choices.items()
            for action in subparser._actions if action.option_strings and action.nargs in (None, "?", "+", "*")
            for value in _values(action)]


CASES = _cases()


def test_the_sweep_is_at_least_two_hundred_cases():
    assert len(CASES) >= 200, len(CASES)


@pytest.mark.parametrize("command, option, value", CASES)
def test_a_bad_value_is_refused_naming_its_option(command, option, value, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a value wrongly accepted must not write into the checkout
    code, err = run_cli([command, f"{option}={value}"], capsys)
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and "Traceback" not in err, err
    assert len(lines) >= 1 and lines[-1].startswith(f"mgu {command}: error:"), err
    assert option in lines[-1], err
    assert not any(tmp_path.iterdir()), "nothing may be written"
