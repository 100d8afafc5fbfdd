"""Committed cells: `mgu table` resumes from what a finished (row, seed) committed, on a fresh
machine too, redoing only the cells that are missing or were made another way."""

from __future__ import annotations

import json
import shutil

import pytest

import mgu_policy.train
from benchmarks import rollout
from benchmarks.table_run import run_table
from tests.benchmarks.test_table import _args


def _counting_train(monkeypatch, fail_on=None):
    real, calls = mgu_policy.train.train, []

    def train(data, variant, out, **kwargs):
        calls.append(f"{variant}_seed{kwargs['seed']}")
        if fail_on is not None and len(calls) == fail_on:
            raise KeyboardInterrupt  # the kill, mid-study
        return real(data, variant, out, **kwargs)

    monkeypatch.setattr(mgu_policy.train, "train", train)
    return calls


def _rows(args):
    return json.loads(args.out.with_suffix(".json").read_text())["rows"]


def test_cells_resume_a_killed_study_and_a_fresh_machine(tmp_path, small_dataset, monkeypatch):
    args = _args(tmp_path, small_dataset)
    args.train_seeds = 2
    cells = tmp_path / "results" / "table1_cells"

    calls = _counting_train(monkeypatch, fail_on=2)
    with pytest.raises(KeyboardInterrupt):
        run_table(args, "mgu table (test)")
    assert calls == ["mgu_only_seed0", "mgu_only_seed1"] and (cells / "mgu_only_seed0" / "cell.json").is_file()
    assert not (cells / "mgu_only_seed1").exists()

    monkeypatch.undo()
    calls = _counting_train(monkeypatch)
    assert run_table(args, "mgu table (test)") == 0
    assert calls == ["mgu_only_seed1"]  # the finished cell was not redone
    first = _rows(args)
    assert first["mgu_only"]["overall"]["n"] == 10
    rollouts = json.loads((cells / "mgu_only_seed1" / "rollouts.json").read_text())
    assert len(rollouts) == 5 and "actions" not in rollouts[0]
    assert (cells / "mgu_only_seed1" / "metrics.jsonl").is_file()

    # a fresh machine: no run folders, no rollout cache; only the committed cells
    shutil.rmtree(args.runs)
    shutil.rmtree(args.cache)

    def must_not_run(*a, **k):
        raise AssertionError("redone work")

    monkeypatch.setattr(mgu_policy.train, "train", must_not_run)
    monkeypatch.setattr(rollout, "run_rollout", must_not_run)
    assert run_table(args, "mgu table (test)") == 0
    assert _rows(args)["mgu_only"]["tasks"] == first["mgu_only"]["tasks"]

    # one cell deleted: only that one is redone
    monkeypatch.undo()
    shutil.rmtree(cells / "mgu_only_seed0")
    calls = _counting_train(monkeypatch)
    assert run_table(args, "mgu table (test)") == 0
    assert calls == ["mgu_only_seed0"]


def test_a_cell_made_another_way_is_redone(tmp_path, small_dataset, monkeypatch, capsys):
    args = _args(tmp_path, small_dataset)
    assert run_table(args, "mgu table (test)") == 0
    args.rollouts = 2  # another protocol: the cell's key differs
    assert run_table(args, "mgu table (test)") == 0
    assert "was made with another recipe, data or protocol; redoing that cell" in capsys.readouterr().err
    cell = json.loads((tmp_path / "results" / "table1_cells" / "mgu_only_seed0" / "cell.json").read_text())
    assert cell["key"]["rollouts_per_task"] == 2 and _rows(args)["mgu_only"]["overall"]["n"] == 10


def test_set_reaches_every_row_that_has_the_field_and_is_part_of_the_cell_key(tmp_path, small_dataset, capsys):
    args = _args(tmp_path, small_dataset)
    args.set = ["crop_max_px=0", "lr_schedule=\"cosine\""]
    assert run_table(args, "mgu table (test)") == 0
    config = json.loads((args.runs / "mgu_only_seed0" / "config.json").read_text())
    assert config["crop_max_px"] == 0 and config["lr_schedule"] == "cosine"
    cell = tmp_path / "results" / "table1_cells" / "mgu_only_seed0" / "cell.json"
    assert json.loads(cell.read_text())["key"]["config"]["crop_max_px"] == 0
    args.set = ["crop_max_px=1", "lr_schedule=\"cosine\""]  # another recipe over the same run folders:
    with pytest.raises(ValueError, match="crop_max_px"):  # refused, naming the field, not silently reused
        run_table(args, "mgu table (test)")


def test_set_refuses_a_field_no_row_has_and_a_value_of_the_wrong_kind():
    from benchmarks.engine import Study
    from benchmarks.table_run import table_overrides

    with pytest.raises(ValueError, match="no requested row .*mgu_only.* has a config field 'chunk_size'"):
        table_overrides(["chunk_size=20"], ["mgu_only"])
    with pytest.raises(ValueError, match="crop_max_px"):
        table_overrides(["crop_max_px=\"three\""], ["mgu_only"])
    fields = table_overrides(["chunk_size=20", "crop_max_px=0"], ["mgu_only", "act"])
    study = Study("data", "cpu", 0, 1, 1, "cache", overrides=fields)
    assert study.overrides_for("act")["chunk_size"] == 20 and "chunk_size" not in study.overrides_for("mgu_only")


def test_a_refused_table_leaves_the_last_config_record_alone(tmp_path, capsys):
    from benchmarks.cli import main

    record = tmp_path / "table1_config.json"
    record.write_text('{"command": "the last good run"}')
    code = main(["table", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "table1"),
                 "--variants", "mgu_only", "--set", "chunk_size=3"])
    assert code == 2 and "no requested row (mgu_only) has a config field 'chunk_size'" in capsys.readouterr().err
    assert record.read_text() == '{"command": "the last good run"}'
