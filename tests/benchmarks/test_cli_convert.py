"""`mgu convert`: the subcommand parses DATA --to lerobot OUT, converts, records its arguments beside
OUT, and a bad dataset fails with the one-line message of `mgu validate`'s problems."""

from __future__ import annotations

import argparse
import json
import shutil

import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli.convert import add_convert
from benchmarks.cli.errors import problem
from benchmarks.cli.vocabulary import resolve_old_positionals
from tests.kitchen_sim.lerobot_data import write_small_dataset

pytest.importorskip("pyarrow")


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="mgu")
    add_convert(parser.add_subparsers(dest="command", required=True))
    args = resolve_old_positionals(parser.parse_args(argv))
    args.command_line = "mgu " + " ".join(argv)
    return args


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_small_dataset(tmp_path_factory.mktemp("episodes") / "data")


def test_convert_writes_the_dataset_and_its_arguments(dataset, tmp_path, capsys):
    out = tmp_path / "lerobot"
    args = _parse(["convert", "--data", str(dataset), "--to", "lerobot", "--out", str(out)])
    assert (args.data, args.out, args.video) == (dataset, out, False)
    assert args.func(args) == 0
    assert json.loads(capsys.readouterr().out)["frames"] == 25
    assert (out / "meta/info.json").exists()
    record = json.loads((tmp_path / "lerobot_config.json").read_text())
    assert record["command"].startswith("mgu convert") and record["args"]["to"] == "lerobot"


def test_convert_knows_only_lerobot(dataset, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        _parse(["convert", "--data", str(dataset), "--to", "rlds", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2 and "invalid choice: 'rlds'" in capsys.readouterr().err


def test_a_bad_dataset_fails_with_the_validation_problems(dataset, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(dataset, bad)
    (bad / "lid_opening/episode_000001.hdf5").unlink()
    args = _parse(["convert", "--data", str(bad), "--to", "lerobot", "--out", str(tmp_path / "out")])
    with pytest.raises(ValueError) as err:
        args.func(args)
    line = problem(err.value)
    assert "fails `mgu validate`" in line and "lid_opening/episode_000001.hdf5: missing" in line
    assert not (tmp_path / "out").exists() and not (tmp_path / "out_config.json").exists()
