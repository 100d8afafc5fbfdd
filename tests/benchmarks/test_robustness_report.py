"""The robustness study's reading: the plan's rule per row, the table, the comparison plot."""

from __future__ import annotations

import json

import pytest

from benchmarks.protocol.stats import wilson
from research.robustness_report import RULE_CONDITIONS, write_report

CONDITIONS = ["none", *RULE_CONDITIONS, "distractors_6"]


def _summary(k, n=50):
    return {"k": k, "n": n, "rate": k / n, "wilson95": list(wilson(k, n))}


def _record(kind, rows):
    from benchmarks.protocol.conditions import VISUAL_CONDITIONS

    sizes = {c: {"family": v.family, "size": v.size, "unit": v.unit}
             for c, v in VISUAL_CONDITIONS.items() if c in CONDITIONS}
    return {"command": f"mgu robustness --runs runs/robust/{kind}", "conditions": CONDITIONS, "sizes": sizes,
            "rows": {row: {c: _summary(k) for c, k in zip(CONDITIONS, ks, strict=True)} for row, ks in rows.items()},
            "missing": {"mgu_only": ["runs/robust/x/mgu_only_seed0"]}}


def _study(tmp_path, nominal, randomised):
    results = tmp_path / "robustness"
    results.mkdir()
    (results / "nominal.json").write_text(json.dumps(_record("nominal", nominal)))
    (results / "randomised.json").write_text(json.dumps(_record("randomised", randomised)))
    report = tmp_path / "robustness.md"
    report.write_text("# Plan\n\nthe rule, written before\n\n## Results\n\nNot run yet.\n")
    return results, report


def test_the_rule_allows_one_shortfall_inside_the_interval_and_no_more(tmp_path):
    # success counts of 50 per condition: none, the four rule conditions, distractors_6
    results, report = _study(
        tmp_path,
        nominal={"proposed": [30, 10, 12, 25, 20, 28], "act": [25, 5, 6, 20, 15, 20]},
        randomised={"proposed": [28, 25, 27, 26, 22, 10],  # drops 6, 2, 4, 12: one inside the interval
                    "act": [20, 12, 20, 19, 14, 18]})      # drops 16, 0, 2, 12: two short
    verdicts = write_report(results, report)
    assert verdicts["proposed"]["works"] and verdicts["proposed"]["short"] == ["colours_20pct"]
    assert verdicts["proposed"]["nominal_cost"] == pytest.approx(4)
    assert not verdicts["act"]["works"] and verdicts["act"]["short"] == ["camera_rot_2deg", "colours_20pct"]
    text = report.read_text()
    assert text.startswith("# Plan\n\nthe rule, written before\n\n## Results\n") and "Not run yet" not in text
    assert "| camera_rot_2deg (rule) | 10/50 [11, 33] | -40 | 25/50 [37, 63] | -6 |" in text
    assert "**works** (colours_20pct short by 12 points, inside the interval) for proposed" in text
    assert "**does not work** for act" in text and "Not scored yet (no trained model): mgu_only" in text
    assert (results / "compare.png").stat().st_size > 1000


def test_a_large_nominal_cost_fails_the_rule_and_a_missing_score_is_named(tmp_path):
    results, report = _study(tmp_path, nominal={"proposed": [40, 10, 10, 30, 30, 30]},
                             randomised={"proposed": [25, 25, 25, 25, 25, 25]})  # robust, but 15 below
    assert not write_report(results, report)["proposed"]["works"]
    (results / "randomised.json").unlink()
    with pytest.raises(FileNotFoundError, match="robustness_study.sh score"):
        write_report(results, report)
