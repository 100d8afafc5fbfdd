"""The data-scaling report: cells pooled per (row, kind, size), seeds' spread, plot, bad names."""

from __future__ import annotations

import json

import pytest

from research.scaling_report import points, read_cell, write_report


def _cell(root, name, successes, n=10):
    folder = root / name
    folder.mkdir(parents=True)
    rollouts = [{"task": "lid_opening", "success": i < successes,
                 "stages": {"reached": i < successes + 1, "grasped": i < successes, "lifted": i < successes,
                            "placed": i < successes, "released": True}} for i in range(n)]
    (folder / "eval.json").write_text(json.dumps({"summary": {
        "overall": {"k": successes, "n": n}, "tasks": {"lid_opening": {"k": successes, "n": n}}},
        "rollouts": rollouts}))
    (folder / "summary.json").write_text(json.dumps({"train_seconds": 120}))
    (folder / "train_command.json").write_text(json.dumps({"command": f"mgu train --out runs/{name}"}))


def _metrics(folder, lrs, val_action):
    epochs = zip(lrs, val_action, strict=True)
    (folder / "metrics.jsonl").write_text("".join(
        json.dumps({"epoch": i + 1, "lr": lr, "val_action": v}) + "\n" for i, (lr, v) in enumerate(epochs)))


def test_seeds_pool_into_one_point_per_row_kind_and_size(tmp_path):
    root = tmp_path / "data_scaling"
    _cell(root, "proposed-noisy-36-s0", 4)
    _cell(root, "proposed-noisy-36-s1", 8)
    _cell(root, "proposed-noisy-144-s0", 9)
    _cell(root, "act-clean-36-s0", 2)
    (root / "proposed-noisy-144-s0" / "sensitivity.json").write_text(json.dumps(
        {"summary": {"all": {"object_gain": 0.42, "arm_gain": 0.05}}}))
    # warm-up to 1.0, then down: half the peak at the fourth epoch (0.48), whose loss is 1.5x the final
    _metrics(root / "proposed-noisy-144-s0", [0.5, 1.0, 0.8, 0.48, 0.2, 0.01], [9, 5, 4, 3, 2.5, 2])
    (root / "proposed-noisy-72-s0").mkdir()  # no eval.json: unfinished, not a point
    report = tmp_path / "data_scaling.md"
    report.write_text("# Plan\n\nwritten before\n\n## Cells\n\nold\n")
    pts = {(p["row"], p["kind"], p["per_task"]): p for p in write_report(root, report)}
    assert set(pts) == {("proposed", "noisy", 36), ("proposed", "noisy", 144), ("act", "clean", 36)}
    both = pts[("proposed", "noisy", 36)]
    assert (both["k"], both["n"], both["seeds"]) == (12, 20, [0, 1])
    assert both["seed_mean"] == pytest.approx(0.6) and both["seed_sd"] == pytest.approx(0.2828, abs=1e-3)
    assert pts[("act", "clean", 36)]["seed_sd"] is None and pts[("act", "clean", 36)]["low"] < 0.2
    text = report.read_text()
    assert text.startswith("# Plan\n\nwritten before\n\n## Cells\n") and "old" not in text.split("## Cells")[1]
    assert "| proposed | noisy | 36 | 2 | 12/20 (60 %) |" in text and "60 ± 28 %" in text
    assert "| `proposed-noisy-36-s0` | 4/10 | 5 | 1 | 0 | 0 | 0 | – | – | – | 2 |" in text  # 6 failures: 5 + 1
    assert "| `proposed-noisy-144-s0` | 9/10 | 0 | 1 | 0 | 0 | 0 | 0.42 | 0.05 | 1.50 | 2 |" in text  # probed
    assert (tmp_path / "data_scaling.png").stat().st_size > 1000
    assert json.loads((root / "points.json").read_text())[0]["row"] == "act"


def test_a_folder_that_is_not_a_cell_is_named(tmp_path):
    _cell(tmp_path, "proposed_noisy_36", 1)
    with pytest.raises(ValueError, match="ROW-KIND-N-sSEED"):
        read_cell(tmp_path / "proposed_noisy_36")
    assert points([]) == []


def test_an_overlay_is_drawn_but_stays_out_of_the_table(tmp_path):
    root, longer = tmp_path / "data_scaling", tmp_path / "data_scaling_4x"
    _cell(root, "proposed-noisy-144-s0", 5)
    report = tmp_path / "data_scaling.md"
    report.write_text("# Plan\n\n## Cells\n")
    write_report(root, report)
    alone = (tmp_path / "data_scaling.png").read_bytes()
    _cell(longer, "proposed-noisy-144-s0", 8)
    _cell(longer, "act-noisy-144-s0", 3)
    write_report(root, report, [(longer, "4x steps")])
    text = report.read_text()
    assert "--overlay " + str(longer) in text and "| act |" not in text and "3/10" not in text
    one_overlay = (tmp_path / "data_scaling.png").read_bytes()
    assert one_overlay != alone
    longest = tmp_path / "data_scaling_8x"
    _cell(longest, "proposed-noisy-144-s0", 9)
    write_report(root, report, [(longer, "4x steps"), (longest, "8x steps")])
    text = report.read_text()
    assert f"--overlay {longer} --overlay-label '4x steps' --overlay {longest} --overlay-label '8x steps'" in text
    assert "9/10" not in text and (tmp_path / "data_scaling.png").read_bytes() != one_overlay


def test_the_command_line_pairs_overlays_with_labels(tmp_path):
    from research.scaling_report import main

    root, other = tmp_path / "a", tmp_path / "b"
    _cell(root, "proposed-noisy-144-s0", 5)
    _cell(other, "proposed-noisy-144-s0", 7)
    report = tmp_path / "a.md"
    report.write_text("## Cells\n")
    main(["--root", str(root), "--report", str(report), "--overlay", str(other)])
    assert f"--overlay {other} --overlay-label 'b'" in report.read_text()  # the folder's name by default
    with pytest.raises(SystemExit):
        main(["--root", str(root), "--report", str(report), "--overlay-label", "x"])


def test_a_root_with_a_dot_in_its_name_gets_its_whole_name_as_the_plot(tmp_path):
    root = tmp_path / "data_scaling_x1.5"  # Path.with_suffix would have cut it to data_scaling_x1.png
    _cell(root, "proposed-noisy-144-s0", 7)
    report = tmp_path / "data_scaling_x1.5.md"
    report.write_text("# Plan\n\n## Cells\n")
    write_report(root, report)
    assert (tmp_path / "data_scaling_x1.5.png").is_file() and not (tmp_path / "data_scaling_x1.png").exists()
    assert "plot `data_scaling_x1.5.png`" in report.read_text()
