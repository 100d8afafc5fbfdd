"""One CLI vocabulary: every old spelling still parses to what its new one does and prints one
notice line naming both; giving both, or neither where one is needed, is one error line."""

from __future__ import annotations

import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli.main import parse_args
from tests.benchmarks.test_cli_errors import run_cli

# (old argv, new argv, the old spelling's name in the notice)
RENAMED = [
    (["validate", "D"], ["validate", "--data", "D"], "the positional DATA"),
    (["convert", "D", "--to", "lerobot", "O"], ["convert", "--data", "D", "--to", "lerobot", "--out", "O"],
     "the positional DATA"),
    (["rerender", "D", "--out", "O"], ["rerender", "--data", "D", "--out", "O"], "the positional DATA"),
    (["rerender", "--data", "D", "--out", "O", "--seed", "3"], ["rerender", "--data", "D", "--out", "O",
                                                                 "--copy-seed", "3"], "--seed"),
    (["eval", "--checkpoint", "R", "--out", "e.json"], ["eval", "--run", "R", "--out", "e.json"], "--checkpoint"),
    (["video", "--checkpoint", "R", "--task", "lid_opening", "--seed", "7", "--out", "v.mp4"],
     ["video", "--run", "R", "--task", "lid_opening", "--rollout-seed", "7", "--out", "v.mp4"], "--checkpoint"),
    (["plots", "--seed", "7"], ["plots", "--rollout-seed", "7"], "--seed"),
    (["export", "--checkpoint", "R", "--out", "X"], ["export", "--run", "R", "--out", "X"], "--checkpoint"),
    (["perf", "--export", "A", "B"], ["perf", "--exported", "A", "B"], "--export"),
]


def _fields(args) -> dict:
    return {k: v for k, v in vars(args).items() if k not in ("command_line", "func")}


@pytest.mark.parametrize("old, new, name", RENAMED, ids=[" ".join(r[0][:2]) for r in RENAMED])
def test_an_old_spelling_parses_as_the_new_one_with_a_notice(old, new, name, capsys):
    new_args = parse_args(new)
    assert capsys.readouterr().err == ""  # the new spelling says nothing
    old_args = parse_args(old)
    err = capsys.readouterr().err
    assert _fields(old_args) == _fields(new_args)
    notes = [line for line in err.splitlines() if "note:" in line]
    assert len(notes) >= 1 and all(" is now " in n for n in notes) and any(name in n for n in notes), err


def test_the_same_option_twice_in_both_spellings_is_one_error_line(capsys):
    code, err = run_cli(["validate", "D", "--data", "D"], capsys)
    assert code == 2 and err.strip().endswith("give --data once: both --data and the old positional DATA are given")


@pytest.mark.parametrize("argv, missing", [(["validate"], "--data"), (["convert", "--to", "lerobot"], "--data"),
                                            (["rerender", "--out", "O"], "--data")])
def test_a_missing_dataset_is_named_by_its_new_option(argv, missing, capsys):
    code, err = run_cli(argv, capsys)
    assert code == 2 and f"the following arguments are required: {missing}" in err.splitlines()[-1]
