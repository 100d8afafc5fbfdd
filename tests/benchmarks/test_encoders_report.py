"""The aiming study's report: its winner rule and the files it writes."""

import json

import pytest

from research import encoders_report


def _tuning(k, n):
    tasks = {t: {"k": k // 5, "n": n // 5, "rate": k / n} for t in ("a", "b", "c", "d", "e")}
    return json.dumps({"summary": {"overall": {"k": k, "n": n, "rate": k / n}, "tasks": tasks}})


def _cell(root, name, k, minutes, encoder="paper", layout=0.0, gain=0.5, n=100, variant="proposed", pretrain=0):
    folder = root / name
    folder.mkdir(parents=True)
    (folder / "tuning.json").write_text(_tuning(k, n))
    (folder / "summary.json").write_text(json.dumps({"train_seconds": minutes * 60, "variant": variant}))
    (folder / "config.json").write_text(json.dumps({"encoder": encoder, "layout_weight": layout,
                                                    "pretrain_steps": pretrain}))
    (folder / "sensitivity.json").write_text(json.dumps({"summary": {"all": {"object_gain": gain, "arm_gain": 0.1}}}))
    return folder


def rows(**cells):
    return {name: {"rate": r, "minutes": m, "privileged": p} for name, (r, m, p) in cells.items()}


def test_rule_best_score_ties_go_to_unprivileged_then_shorter():
    assert encoders_report.choose(rows(a=(0.80, 30, False), b=(0.95, 30, False))) == "b"
    assert encoders_report.choose(rows(a=(0.88, 30, False), b=(0.95, 30, True))) == "a"  # within 10 points
    assert encoders_report.choose(rows(a=(0.80, 30, False), b=(0.95, 30, True))) == "b"  # 15 points: no tie
    assert encoders_report.choose(rows(a=(0.90, 40, False), b=(0.91, 20, False))) == "b"
    assert encoders_report.choose(rows(a=(0.99, 60, False), b=(0.50, 20, False))) == "b"  # a is too slow
    assert encoders_report.choose(rows(a=(0.99, 60, False))) is None


def test_report_writes_json_and_table_and_reads_evaluation_cells(tmp_path):
    root = tmp_path / "encoders"
    _cell(root, "det", 70, 30)
    _cell(root, "kp_det_layout", 90, 44, encoder="keypoints", layout=1000.0, gain=0.8)
    for seed, k in ((0, 45), (1, 47)):
        folder = root / "eval" / f"kp_det_layout-s{seed}"
        folder.mkdir(parents=True)
        (folder / "eval.json").write_text(json.dumps({"summary": {"overall": {"k": k, "n": 50}}}))
        (folder / "summary.json").write_text(json.dumps({"train_seconds": 40 * 60}))
        (folder / "sensitivity.json").write_text(json.dumps({"summary": {"all": {"object_gain": 0.7 + seed / 10}}}))
    assert encoders_report.main([str(root), "--out", str(tmp_path / "out")]) == 0
    report = json.loads((tmp_path / "out.json").read_text())
    assert report["winner"] == "kp_det_layout" and report["chosen"] == "keypoints"
    assert report["paper_budget"]["eval_pooled_rate"] == pytest.approx(0.92)
    assert report["paper_budget"]["train_seeds"] == 2 and report["paper_budget"]["train_minutes_median"] == 40
    assert report["object_gain"] == pytest.approx(0.75)
    assert "`kp_det_layout` (winner)" in (tmp_path / "out_cells.md").read_text()


def test_no_cells_is_one_clear_error(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit):
        encoders_report.main([str(tmp_path / "empty"), "--out", str(tmp_path / "o")])
    assert "no finished cell" in capsys.readouterr().err


def test_a_baseline_cell_from_elsewhere_takes_part(tmp_path):
    root = tmp_path / "encoders"
    _cell(root, "kp", 38, 44, encoder="keypoints")
    base = _cell(tmp_path / "recipe", "proposed_corrnoise", 53, 42)
    assert encoders_report.main([str(root), "--baseline", f"recipe={base}", "--out", str(tmp_path / "o")]) == 0
    report = json.loads((tmp_path / "o.json").read_text())
    assert report["winner"] == "recipe" and report["chosen"] == "paper"
    with pytest.raises(SystemExit):
        encoders_report.main([str(root), "--baseline", str(base), "--out", str(tmp_path / "o")])


def test_second_round_cells_replace_the_winner_only_by_the_margin_on_the_same_200(tmp_path):
    root = tmp_path / "encoders"
    _cell(root, "fast", 89, 34)
    (root / "fast" / "tuning200.json").write_text(_tuning(169, 200))
    _cell(root, "pre", 178, 31, n=200, pretrain=1500)  # 9 more: not enough
    _cell(root, "nokl", 199, 30, n=200, variant="mgu_only")  # another row: never the winner
    assert encoders_report.main([str(root), "--out", str(tmp_path / "o")]) == 0
    report = json.loads((tmp_path / "o.json").read_text())
    assert report["winner"] == "fast" and report["cells"]["pre"]["privileged"]
    assert "`nokl` (mgu_only)" in (tmp_path / "o_cells.md").read_text()
    _cell(root, "shift", 181, 33, n=200)  # 12 more, not privileged: beats pre's 190 within the margin
    _cell(root, "pre2", 190, 31, n=200, pretrain=1500)
    _cell(root, "slow", 199, 50, n=200)  # over the budget
    assert encoders_report.main([str(root), "--out", str(tmp_path / "o")]) == 0
    assert json.loads((tmp_path / "o.json").read_text())["winner"] == "shift"


def test_a_cell_trained_on_props_copies_is_labelled_sim_rerendering_and_loses_ties(tmp_path):
    root = tmp_path / "encoders"
    _cell(root, "fast", 89, 34)
    (root / "fast" / "tuning200.json").write_text(_tuning(169, 200))
    props = _cell(root, "props", 185, 30, n=200)
    (props / "data_rerender.json").write_text(json.dumps({"ranges": {"props_cm": 2.5}}))
    plain = _cell(root, "copies", 180, 33, n=200)
    (plain / "data_rerender.json").write_text(json.dumps({"ranges": {"light": 0.3}}))  # props not moved
    assert encoders_report.main([str(root), "--out", str(tmp_path / "o")]) == 0
    report = json.loads((tmp_path / "o.json").read_text())
    assert report["cells"]["props"]["privileged"] and report["cells"]["props"]["sim_rerendering"]
    assert not report["cells"]["copies"]["privileged"]
    assert report["winner"] == "copies"  # 185 and 180 tie within the margin: the unprivileged one
    assert "| `props` | paper | sim re-rendering |" in (tmp_path / "o_cells.md").read_text()


def test_only_cells_at_the_paper_budget_can_win(tmp_path):
    root = tmp_path / "encoders"
    _cell(root, "fast", 89, 34)
    (root / "fast" / "tuning200.json").write_text(_tuning(169, 200))
    more = _cell(root, "more_data", 190, 36, n=200)  # 21 more successes, but at 144 per task
    (more / "dataset.json").write_text(json.dumps({"data": "d144", "demonstrations_per_task": 144}))
    first = _cell(root, "first_144", 99, 20)  # a first-round cell at 144 per task
    (first / "dataset.json").write_text(json.dumps({"data": "d144", "demonstrations_per_task": 144}))
    assert encoders_report.main([str(root), "--out", str(tmp_path / "o")]) == 0
    report = json.loads((tmp_path / "o.json").read_text())
    assert report["winner"] == "fast"
    assert report["cells"]["more_data"]["demos_per_task"] == 144 and report["cells"]["fast"]["demos_per_task"] == 36
    assert "| `more_data` | paper | no | 144 | 190/200 |" in (tmp_path / "o_cells.md").read_text()


def test_dataset_record_counts_demonstrations_not_copies(tmp_path):
    episodes = [{"task": t, "seed": s, "copy": c} for t in ("a", "b") for s in range(3) for c in range(4)]
    episodes.append({"task": "b", "seed": 99})
    (tmp_path / "manifest.json").write_text(json.dumps({"episodes": episodes}))
    record = encoders_report.dataset_record(tmp_path)
    assert record == {"data": str(tmp_path), "demonstrations_per_task": 3}
    (tmp_path / "manifest.json").write_text(json.dumps({"episodes": []}))
    with pytest.raises(ValueError, match="lists no episodes.*mgu demos"):
        encoders_report.dataset_record(tmp_path)


def test_the_plot_names_the_winner_and_no_two_crowded_cells():
    cells = {"a": {"rate": 0.80, "minutes": 30.0}, "b": {"rate": 0.81, "minutes": 31.0},
             "c": {"rate": 0.50, "minutes": 31.0}, "w": {"rate": 0.79, "minutes": 30.5}}
    named = encoders_report.labelled_cells(cells, winner="w")
    assert named == {"w", "c"}  # a and b crowd the winner; c lies 29 points below
    assert encoders_report.labelled_cells(cells, winner=None) == {"b", "c"}


def _eval_cell(root, name, seed, successes, tuning_k=None):
    folder = root / "eval" / f"{name}-s{seed}"
    folder.mkdir(parents=True)
    rollouts = [{"task": "a", "seed": 1000000 + i, "success": bool(s)} for i, s in enumerate(successes)]
    k = sum(successes)
    (folder / "eval.json").write_text(json.dumps({"summary": {"overall": {"k": k, "n": len(successes)}},
                                                  "rollouts": rollouts}))
    (folder / "summary.json").write_text(json.dumps({"train_seconds": 25 * 60}))
    if tuning_k is not None:
        (folder / "tuning.json").write_text(_tuning(tuning_k, 200))


def test_the_winners_seeds_pool_on_the_tuning_seeds_and_pair_against_another_cell(tmp_path):
    root = tmp_path / "encoders"
    _cell(root, "new", 90, 25)
    _cell(root, "old", 70, 30)
    for seed in (0, 1):
        _eval_cell(root, "new", seed, [1] * 15 + [0] * 5, tuning_k=180 - 30 * seed)
        _eval_cell(root, "old", seed, [1] * 18 + [0] * 2)
    assert encoders_report.main([str(root), "--out", str(tmp_path / "out"), "--against", "old"]) == 0
    report = json.loads((tmp_path / "out.json").read_text())
    assert report["winner"] == "new"
    assert report["paper_budget"]["per_seed"] == [15, 15]
    assert report["paper_budget"]["tuning_pooled"] == {"k": 330, "n": 400, "rate": 0.825, "per_seed": [180, 150],
                                                       "train_seeds": 2}
    paired = report["against"]["old"]
    assert paired["difference"] == pytest.approx(-0.15) and paired["low"] < -0.05 and paired["high"] <= 0
    assert paired["episodes"] == 20 and paired["train_seeds_row"] == 2


def test_against_a_cell_without_evaluation_seeds_is_one_clear_error(tmp_path, capsys):
    root = tmp_path / "encoders"
    _cell(root, "new", 90, 25)
    _eval_cell(root, "new", 0, [1, 0])
    with pytest.raises(SystemExit):
        encoders_report.main([str(root), "--out", str(tmp_path / "out"), "--against", "nowhere"])
    assert "--against nowhere: no scored cell" in capsys.readouterr().err
