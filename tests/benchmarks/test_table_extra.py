"""`mgu table --extra NAME=MODULE:CLASS`: an external policy is one more row, scored and written as the
built-in rows are; a bad extra row is refused before anything trains."""

from __future__ import annotations

import csv
import json
import re

import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli.table import table_request
from benchmarks.protocol.rules import PROTOCOL_VERSION
from benchmarks.protocol.stats import wilson
from benchmarks.study.run import run_table
from tests.benchmarks.test_plugin import PLUGINS
from tests.benchmarks.test_table import _args


def test_an_external_row_has_the_columns_and_intervals_of_a_built_in_row(tmp_path, small_dataset):
    args = _args(tmp_path, small_dataset)
    args.extra, args.extra_arg = [f"hold={PLUGINS}:Hold"], ["hold.offset=0.05"]
    assert run_table(table_request(args), "mgu table (test)") == 0
    record = json.loads(args.out.with_suffix(".json").read_text())
    built_in, external = record["rows"]["mgu_only"], record["rows"]["hold"]
    assert record["protocol_version"] == PROTOCOL_VERSION and record["track"] == "vision"
    assert external["agent"].startswith("policy:") and external["external"] is True
    assert set(built_in) == set(external) - {"agent", "external"}
    assert set(built_in["tasks"]) == set(external["tasks"]) and external["overall"]["n"] == built_in["overall"]["n"] == 5
    for row in (built_in, external):
        assert len(row["fingerprints"]) == 1
        for summary in (*row["tasks"].values(), row["overall"]):
            assert summary["wilson95"] == list(wilson(summary["k"], summary["n"]))

    with open(args.out.with_suffix(".csv")) as f:
        header, *lines = list(csv.reader(f))
    assert [line[0] for line in lines] == ["mgu_only", "hold", "blind", "expert"]  # the reference rows last
    assert all(len(line) == len(header) for line in lines)

    md = args.out.with_suffix(".md").read_text().splitlines()
    (mgu_line,) = [line for line in md if line.startswith("| MGU only |")]
    (hold_line,) = [line for line in md if line.startswith("| hold (external) |")]
    assert mgu_line.count("|") == hold_line.count("|")
    lo, hi = external["overall"]["wilson95"]
    assert f"| [{100 * lo:.0f}, {100 * hi:.0f}] |" in hold_line
    assert f"- protocol_version: {PROTOCOL_VERSION}" in md
    assert any(line.startswith("| blind floor (mean demonstration) |") for line in md)
    assert any(line.startswith("| expert (privileged) |") for line in md)
    floor, expert = record["rows"]["blind"], record["rows"]["expert"]
    assert floor["reference"] and expert["reference"] and not floor["external"]
    assert floor["agent"] == f"blind:{small_dataset}" and expert["overall"]["n"] == 5
    assert expert["overall"]["rate"] >= 0.8  # the scripted planner on the same seeds


@pytest.mark.parametrize("extra, extra_arg, phrase", [
    (["mgu_only=tests.benchmarks.plugins:Hold"], None, "--extra mgu_only: that is a built-in row"),
    ([f"hold={PLUGINS}:Hold"], ["other.offset=1"], "--extra-arg other.offset: no --extra row is called 'other'"),
    ([f"hold={PLUGINS}:Hold"], ["offset=1"], "--extra-arg takes NAME.KEY=VALUE"),
    ([f"hold={PLUGINS}:NoAct"], None, "NoAct has no act() method"),
    ([f"my row={PLUGINS}:Hold"], None, "a row name is letters, digits"),
])
def test_a_bad_extra_row_is_refused_before_anything_trains(extra, extra_arg, phrase, tmp_path, monkeypatch):
    import mgu_policy.training.loop

    monkeypatch.setattr(mgu_policy.training.loop, "train", lambda *a, **k: pytest.fail("trained before checking --extra"))
    args = _args(tmp_path, tmp_path / "no_data")
    args.extra, args.extra_arg = extra, extra_arg
    with pytest.raises(ValueError, match=re.escape(phrase)):
        run_table(table_request(args), "mgu table (test)")


def test_the_table_command_takes_extra_rows_and_their_arguments():
    from benchmarks.cli.main import parse_args

    args = parse_args(["table", "--data", "d", "--extra", f"hold={PLUGINS}:Hold", "--extra", "floor=m:P",
                       "--extra-arg", "hold.offset=0.5"])
    assert args.extra == [f"hold={PLUGINS}:Hold", "floor=m:P"] and args.extra_arg == ["hold.offset=0.5"]
    assert parse_args(["table", "--data", "d"]).extra is None
