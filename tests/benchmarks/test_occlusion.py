"""`mgu occlusion` names every requested row that has no trained model, with the command that
trains it, lists it as missing in the results, and refuses to run when no row is trained."""

from __future__ import annotations

import json

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli.main import main
from benchmarks.study import scoring
from kitchen_sim import TASK_NAMES


def _occlusion(tmp_path, *variants: str) -> list[str]:
    return ["occlusion", "--runs", str(tmp_path / "runs"), "--variants", *variants,
            "--conditions", "none", "blank_top", "--rollouts", "1", "--workers", "1",
            "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "results" / "occlusion")]


def test_no_trained_row_is_an_error_naming_each_missing_run(tmp_path, capsys):
    assert main(_occlusion(tmp_path, "proposed", "act")) == 2
    err = capsys.readouterr().err.splitlines()
    for variant in ("proposed", "act"):
        run = tmp_path / "runs" / f"{variant}_seed0"
        (line,) = [e for e in err if f"no trained {variant} model" in e]
        assert f"in {run} " in line
        assert f"mgu train --data DATA --variant {variant} --out {run}" in line
    assert err[-1].startswith("mgu occlusion: error: none of the requested rows (proposed, act)")
    assert not (tmp_path / "results" / "occlusion.json").exists()


def test_a_missing_row_is_reported_and_listed_beside_the_trained_ones(tmp_path, capsys,
                                                                       monkeypatch):
    (tmp_path / "runs" / "mgu_only_seed0" / "best").mkdir(parents=True)  # as good as trained here
    evaluated = []

    def fake_evaluate(spec, tasks, rollouts, conditions, **kwargs):
        evaluated.append(spec)
        return [{"condition": c, "task": t, "success": c == "none"} for c in conditions for t in tasks]

    monkeypatch.setattr(scoring, "evaluate", fake_evaluate)
    assert main(_occlusion(tmp_path, "proposed", "mgu_only")) == 0
    out, err = capsys.readouterr()
    assert evaluated == [f"run:{tmp_path / 'runs' / 'mgu_only_seed0'}", "expert"]
    assert "the blind floor row is left out: no run here records the dataset" in err  # and the fix: --data
    missing_run = tmp_path / "runs" / "proposed_seed0"
    assert f"no trained proposed model in {missing_run}" in err and "mgu_only" not in err
    record = json.loads((tmp_path / "results" / "occlusion.json").read_text())
    assert record["missing"] == {"proposed": [str(missing_run)]}
    assert list(record["rows"]) == ["mgu_only", "expert"]
    assert record["rows"]["expert"]["none"]["reference"] is True
    assert record["rows"]["mgu_only"]["none"]["k"] == len(TASK_NAMES)
    md = (tmp_path / "results" / "occlusion.md").read_text()
    assert f"Missing (no trained model): Proposed (MGU + KL alignment) (`{missing_run}`)" in md
    assert "Missing" in out
    assert "| expert (privileged) |" in md


def test_the_blind_floor_replays_the_data_the_runs_record_or_give(tmp_path, small_dataset, monkeypatch):
    run = tmp_path / "runs" / "mgu_only_seed0"
    (run / "best").mkdir(parents=True)
    data = small_dataset
    (run / "train_command.json").write_text(json.dumps({"args": {"data": str(data)}}))
    evaluated = []

    def fake_evaluate(spec, tasks, rollouts, conditions, **kwargs):
        evaluated.append(spec)
        return [{"condition": c, "task": t, "success": True} for c in conditions for t in tasks]

    monkeypatch.setattr(scoring, "evaluate", fake_evaluate)
    assert main(_occlusion(tmp_path, "mgu_only")) == 0
    assert evaluated[1:] == [f"blind:{data}", "expert"]
    md = (tmp_path / "results" / "occlusion.md").read_text()
    assert "| blind floor (mean demonstration) |" in md
    evaluated.clear()
    import shutil

    given = tmp_path / "given"
    shutil.copytree(small_dataset, given)
    assert main([*_occlusion(tmp_path, "mgu_only"), "--data", str(given)]) == 0
    assert evaluated[1] == f"blind:{given}"
    evaluated.clear()
    assert main([*_occlusion(tmp_path, "mgu_only"), "--no-floors"]) == 0
    assert evaluated == [f"run:{run}"]


def test_the_gate_weights_per_view_under_each_condition_are_recorded_and_drawn(tmp_path, monkeypatch):
    (tmp_path / "runs" / "proposed_seed0" / "best").mkdir(parents=True)
    weights = {"none": [0.4, 0.3, 0.3], "blank_top": [0.0, 0.6, 0.4]}

    def fake_evaluate(spec, tasks, rollouts, conditions, **kwargs):
        return [{"condition": c, "task": t, "success": True,
                 "gates": [[[w] * 2 for w in weights[c]]] * 3} for c in conditions for t in tasks]  # (T, V, D)

    monkeypatch.setattr(scoring, "evaluate", fake_evaluate)
    assert main(_occlusion(tmp_path, "proposed")) == 0
    record = json.loads((tmp_path / "results" / "occlusion.json").read_text())
    assert record["gates"]["proposed"] == weights
    assert (tmp_path / "results" / "occlusion_gates_proposed.png").read_bytes()[:4] == b"\x89PNG"


def test_the_gate_table_gives_the_blanked_views_change():
    from benchmarks.study.occlusion import gate_lines

    gates = {"proposed": {"none": [0.4, 0.3, 0.3], "blank_top": [0.1, 0.5, 0.4], "blank_side": [0.4, 0.3, 0.3],
                          "blank_hand": [0.5, 0.4, 0.1]}, "mgu_only": {"none": [0.3, 0.3, 0.4]}}
    lines = gate_lines(gates)
    assert lines[-1] == ("| Proposed (MGU + KL alignment) | 0.40 / 0.30 / 0.30 | 0.10 / 0.50 / 0.40 | 0.40 / 0.30 / 0.30 "
                         "| 0.50 / 0.40 / 0.10 | -0.30 / +0.00 / -0.20 |")
    assert not any("MGU only" in x for x in lines) and gate_lines({}) == []


def test_a_fixed_fusion_reports_no_gate(tmp_path, monkeypatch):
    (tmp_path / "runs" / "concat_kl_seed0" / "best").mkdir(parents=True)

    def fake_evaluate(spec, tasks, rollouts, conditions, **kwargs):  # concatenation: 1/3 per view, always
        return [{"condition": c, "task": t, "success": True, "gates": [[[1 / 3] * 2] * 3] * 3}
                for c in conditions for t in tasks]

    monkeypatch.setattr(scoring, "evaluate", fake_evaluate)
    assert main(_occlusion(tmp_path, "concat_kl")) == 0
    record = json.loads((tmp_path / "results" / "occlusion.json").read_text())
    assert record["gates"] == {} and record["rows"]["concat_kl"]
    assert not (tmp_path / "results" / "occlusion_gates_concat_kl.png").exists()


def test_every_training_seed_is_scored_and_pooled_and_a_missing_seed_is_named(tmp_path, capsys, monkeypatch):
    for seed in (0, 1):
        (tmp_path / "runs" / f"mgu_only_seed{seed}" / "best").mkdir(parents=True)

    def fake_evaluate(spec, tasks, rollouts, conditions, **kwargs):  # seed 0 solves lid_opening only, seed 1 all
        every = spec.endswith("seed1")
        return [{"condition": c, "task": t, "success": every or t == tasks[0]} for c in conditions for t in tasks]

    monkeypatch.setattr(scoring, "evaluate", fake_evaluate)
    assert main(_occlusion(tmp_path, "mgu_only") + ["--train-seeds", "3"]) == 0
    err = capsys.readouterr().err
    assert f"no trained mgu_only model in {tmp_path / 'runs' / 'mgu_only_seed2'}" in err
    record = json.loads((tmp_path / "results" / "occlusion.json").read_text())
    row = record["rows"]["mgu_only"]["none"]
    assert (row["k"], row["n"], row["train_seeds"]) == (1 + len(TASK_NAMES), 2 * len(TASK_NAMES), [0, 1])
    assert row["per_seed"] == [1 / len(TASK_NAMES), 1.0] and record["train_seeds"] == 3
    assert "(seeds 20/100 %)" in (tmp_path / "results" / "occlusion.md").read_text()


def test_a_protocol_1_run_is_refused_under_protocol_2_naming_both(tmp_path, capsys):
    run = tmp_path / "runs" / "mgu_only_seed0"
    (run / "best").mkdir(parents=True)
    (run / "summary.json").write_text("{}")  # no protocol recorded: protocol 1's episodes
    assert main([*_occlusion(tmp_path, "mgu_only"), "--protocol", "2", "--no-floors"]) == 2
    err = capsys.readouterr().err
    assert "was trained on protocol 1's episodes and cannot be scored under protocol 2: give --protocol 1" in err
