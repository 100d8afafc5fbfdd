"""The recipe study's report: the rule of results/recipe.md applied to finished cells."""

from __future__ import annotations

import json

import pytest

from research.recipe_report import qualifies, write_report


def _cell(root, name, *, use_kl, below_alpha, kl_grad, val_action, view_gap, successes=5, norm="global"):
    folder = root / name
    folder.mkdir(parents=True)
    metrics = [{"epoch": e, "kl_below_alpha_fraction": below_alpha, "grad_norm_encoder_kl": kl_grad,
                "grad_norm_encoder_action": 1.0, **({"success_rate": 0.5} if e % 2 == 0 else {})}
               for e in range(1, 5)]
    (folder / "metrics.jsonl").write_text("\n".join(json.dumps(m) for m in metrics) + "\n")
    (folder / "summary.json").write_text(json.dumps({"variant": "proposed", "epochs": 4, "train_seconds": 60,
                                                     "config": {"use_kl": use_kl,
                                                                "action_normalisation": norm}}))
    rollouts = [{"task": "lid_opening", "success": i < successes,
                 "stages": {"reached": i < 8, "grasped": i < 6, "lifted": i < 5, "placed": i < 5,
                            "released": True}} for i in range(10)]
    (folder / "tuning.json").write_text(json.dumps({"summary": {
        "overall": {"k": successes, "n": 10}, "tasks": {"lid_opening": {"k": successes, "n": 10}}},
        "rollouts": rollouts}))
    (folder / "val_diagnostics.json").write_text(json.dumps({"action": val_action,
                                                             "view_gap_relative_median": view_gap}))
    (folder / "train_command.json").write_text(json.dumps({"command": f"mgu train --out runs/{name}"}))


def test_the_rule_and_the_table(tmp_path):
    root = tmp_path / "recipe"
    _cell(root, "mgu_only", use_kl=False, below_alpha=0.0, kl_grad=0.0, val_action=0.010, view_gap=0.5)
    _cell(root, "good", use_kl=True, below_alpha=0.0, kl_grad=0.2, val_action=0.011, view_gap=0.2)
    _cell(root, "inert", use_kl=True, below_alpha=0.0, kl_grad=0.0, val_action=0.010, view_gap=0.5)
    _cell(root, "worse", use_kl=True, below_alpha=0.5, kl_grad=0.0, val_action=0.013, view_gap=0.1)
    _cell(root, "other_units", use_kl=True, below_alpha=0.0, kl_grad=0.2, val_action=0.05, view_gap=0.2, norm="raw")
    (root / "good" / "sensitivity.json").write_text(json.dumps({"summary": {"all": {"object_gain": 0.31,
                                                                                      "arm_gain": 0.12}}}))
    (root / "unfinished").mkdir()  # no tuning.json: not a cell yet
    report = tmp_path / "recipe.md"
    report.write_text("# Study\n\nrule text\n\n## Cells\n\nold table\n")
    (tmp_path / "recipe_floor.json").write_text(json.dumps({"command": "mgu eval --policy floor",
                                                            "summary": {"overall": {"k": 49, "n": 100}}}))
    cells = {c["cell"]: c for c in write_report(root, report)}
    assert set(cells) == {"mgu_only", "good", "inert", "worse", "other_units"}
    assert qualifies(cells["other_units"], cells["mgu_only"]) == (None, "raw action units, not compared")
    reference = cells["mgu_only"]
    assert qualifies(cells["good"], reference)[0] is True
    assert qualifies(cells["inert"], reference) == (False, "inert; view gap not below mgu_only")
    assert qualifies(cells["worse"], reference) == (False, "val action > 1.2 x mgu_only")
    assert qualifies(reference, reference)[0] is None
    text = report.read_text()
    assert text.startswith("# Study\n\nrule text\n\n## Cells\n") and "old table" not in text
    assert "**Floor**: the mean demonstration replayed open loop, blind to the images, scores 49/100 (49 %" in text
    assert "| `good` | 5/10 (50 %) |" in text and "| `lid_opening`" not in text
    assert "| 0.31 | 0.12 | 1 |" in text.split("| `good` |")[1].splitlines()[0]  # the probed gains, then minutes
    assert "| – | – | 1 |" in text.split("| `inert` |")[1].splitlines()[0]  # not probed
    assert "| `good` | 5/10 | 2 | 2 | 1 | 0 | 0 |" in text  # never reached, not grasped, not lifted
    assert json.loads((root / "cells.json").read_text())[0]["cell"] == "good"
    assert (tmp_path / "recipe_gains.png").stat().st_size > 0 and "plot `recipe_gains.png`" in text


def test_a_report_without_the_heading_is_refused(tmp_path):
    (tmp_path / "recipe").mkdir()
    report = tmp_path / "recipe.md"
    report.write_text("# no heading\n")
    with pytest.raises(ValueError, match="no '## Cells' heading"):
        write_report(tmp_path / "recipe", report)
