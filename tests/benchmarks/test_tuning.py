"""Hyperparameter tuning: `mgu train --set`, the tuning seed range, and the sweep report."""

from __future__ import annotations

import json

import pytest

from benchmarks.cli.main import _overrides, main
from benchmarks.protocol.rollout import evaluate
from kitchen_sim.seeds import TUNING
from research.tuning import sweep_rows, write_report


def test_set_values_are_parsed_as_json_else_text():
    assert _overrides(["chunk_size=20", "lr=3e-4", "task_conditioning=concat",
                       "backbone_channels=[16,32]"]) == {
        "chunk_size": 20, "lr": 3e-4, "task_conditioning": "concat", "backbone_channels": [16, 32]}
    assert _overrides(None) == {}
    for bad in (["chunk_size"], ["=3"], ["chunk_size="]):
        with pytest.raises(ValueError, match="FIELD=VALUE"):
            _overrides(bad)
    with pytest.raises(ValueError, match="given twice"):
        _overrides(["lr=1e-3", "lr=1e-4"])


def test_evaluate_on_tuning_seeds_uses_them(tmp_path):
    results = evaluate("random", ["ball_transport"], 2, cache=tmp_path, progress=False, seed_range="tuning")
    assert [r["seed"] for r in results] == TUNING.seeds("ball_transport", 2)
    with pytest.raises(ValueError, match="valid: evaluation, tuning"):
        evaluate("random", ["ball_transport"], 1, cache=tmp_path, progress=False, seed_range="test")


def test_train_set_changes_the_saved_config(tmp_path, small_dataset, capsys):
    out = tmp_path / "k4"
    assert main(["train", "--data", str(small_dataset), "--variant", "act", "--out", str(out),
                 "--epochs", "1", "--selection-rollouts", "0", "--set", "chunk_size=4"]) == 0
    assert json.loads((out / "config.json").read_text())["chunk_size"] == 4
    record = json.loads((out / "train_command.json").read_text())
    assert record["command"].startswith("mgu train --data") and "chunk_size=4" in record["command"]
    capsys.readouterr()
    # the finished run is not silently reused for another config, and keeps its record
    assert main(["train", "--data", str(small_dataset), "--variant", "act", "--out", str(out),
                 "--epochs", "1", "--selection-rollouts", "0", "--set", "chunk_size=5"]) == 2
    assert "chunk_size=4 (asked 5); use a new --out" in capsys.readouterr().err
    assert json.loads((out / "train_command.json").read_text()) == record
    assert main(["train", "--data", str(small_dataset), "--variant", "act", "--out", str(tmp_path / "bad"),
                 "--epochs", "1", "--set", "temporal_ensemble=False"]) == 2
    assert "must be a boolean" in capsys.readouterr().err
    assert main(["train", "--data", str(small_dataset), "--variant", "act", "--out", str(tmp_path / "bad"),
                 "--epochs", "1", "--set", "chunk=4"]) == 2
    assert "ACTConfig has no fields ['chunk']" in capsys.readouterr().err


def _fake_run(root, name, k=None, n=30):
    run = root / name
    run.mkdir(parents=True)
    (run / "summary.json").write_text(json.dumps({
        "epochs": 100, "train_seconds": 360.0, "best_val_loss": 0.12, "best_val_epoch": 90,
        "selected_by": "success_rate", "best_success_epoch": 75}))
    (run / "train_command.json").write_text(json.dumps({"command": f"mgu train --out {name}"}))
    if k is not None:
        (run / "tuning.json").write_text(json.dumps({"summary": {"overall": {"k": k, "n": n, "rate": k / n}}}))


def test_sweep_report_lists_every_run_and_its_tuning_score(tmp_path):
    _fake_run(tmp_path / "sweep", "k15", k=9)
    _fake_run(tmp_path / "sweep", "k5")  # trained, not yet scored
    (tmp_path / "sweep" / "empty").mkdir()  # no summary: not a finished run
    rows = sweep_rows(tmp_path / "sweep")
    assert [r["name"] for r in rows] == ["k15", "k5"]
    write_report(rows, tmp_path / "report", "ACT sweep")
    md = (tmp_path / "report.md").read_text()
    assert "| k15 | 100 | 6.0 | 0.1200 (90) | closed loop (75) | 9/30 (30 %) | [17, 48] |" in md
    assert "| k5 |" in md and "not scored | – |" in md
    assert "`mgu train --out k15`" in md
    assert json.loads((tmp_path / "report.json").read_text())[0]["tuning"]["k"] == 9


def test_a_score_made_on_the_evaluation_seeds_is_refused(tmp_path):
    _fake_run(tmp_path, "k15", k=9)
    (tmp_path / "k15" / "tuning_config.json").write_text(json.dumps({"args": {"seed_range": "evaluation"}}))
    with pytest.raises(ValueError, match="not made on the tuning seeds"):
        sweep_rows(tmp_path)
