"""The three-seed study's report from committed cells: per-seed rates, the paired verdicts of the
rule in results/study.md, and failure stages that add up to the failures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kitchen_sim import TASK_NAMES
from research.study_report import study, verdict, write_report

STAGES_OF = {  # a failure's latched stages -> where it stopped
    "never reached": {"reached": False, "grasped": False, "lifted": False, "placed": False, "released": False},
    "grasped, not lifted": {"reached": True, "grasped": True, "lifted": False, "placed": False, "released": False},
}


def _cell(cells, name, rate, rng, kl=None):
    folder = cells / name
    folder.mkdir(parents=True)
    rollouts = []
    for task in TASK_NAMES:
        for seed in range(20):
            success = bool(rng.random() < rate)
            stopped = "never reached" if seed % 2 else "grasped, not lifted"
            stages = {k: True for k in STAGES_OF["never reached"]} if success else STAGES_OF[stopped]
            rollouts.append({"task": task, "seed": 1_000_000 + seed, "success": success, "stages": stages,
                             "condition": "none"})
    (folder / "rollouts.json").write_text(json.dumps(rollouts))
    metrics = [{"epoch": e, "view_gap_median": 2.0 if kl is not None else 10.0 + e,
                **({"kl_below_alpha_fraction": kl, "grad_norm_encoder_kl": 1.0,
                    "grad_norm_encoder_action": 4.0} if kl is not None else {})} for e in range(1, 11)]
    (folder / "metrics.jsonl").write_text("\n".join(json.dumps(m) for m in metrics) + "\n")
    (folder / "cell.json").write_text(json.dumps({"dataset_fingerprint": f"data-of-{name}", "machine": "a VM"}))
    return rollouts


def test_verdicts_failures_and_kl_activity_from_fixed_random_cells(tmp_path):
    rng = np.random.default_rng(7)
    cells = tmp_path / "cells"
    failures = {}
    for seed in range(3):
        _cell(cells, f"proposed_seed{seed}", 0.8, rng, kl=0.25)
        worse = _cell(cells, f"mgu_only_seed{seed}", 0.3, rng)
        failures[seed] = sum(not r["success"] for r in worse)
    record = study(cells, ["proposed", "mgu_only", "act"], draws=2000)
    assert set(record["rows"]) == {"proposed", "mgu_only"}  # act has no cell: not a row
    mgu_only = record["rows"]["mgu_only"]
    assert mgu_only["seeds"] == [0, 1, 2] and mgu_only["overall"]["n"] == 300
    assert mgu_only["failures_total"] == sum(failures.values()) == 300 - mgu_only["overall"]["k"]
    assert mgu_only["failures"]["never reached"] + mgu_only["failures"]["grasped, not lifted"] == mgu_only["failures_total"]
    comparison = record["comparisons"]["mgu_only"]
    assert comparison["difference"] < -0.3 and comparison["verdict"] == "holds: worse"
    assert comparison["paper_reading"] == "reproduced"  # the paper: mgu_only 34/50 below proposed's 42/50
    assert record["rows"]["proposed"]["kl_activity"][0] == {"below_alpha": 0.25, "grad_ratio": 0.25}
    assert record["rows"]["mgu_only"]["kl_activity"][0]["below_alpha"] is None
    assert record["rows"]["mgu_only"]["view_gap"] == {0: 20.0, 1: 20.0, 2: 20.0}  # the last epoch's

    out = tmp_path / "results" / "study_results"
    write_report(cells, out, ["proposed", "mgu_only"], "test", draws=500)
    md = out.with_suffix(".md").read_text()
    assert "| 34/50 (68 %) |" in md and "| MGU only | 34 / 42 |" in md and "holds: worse" in md and "Is the KL term active" in md
    assert "| MGU only | 20 / 20 / 20 |" in md and "| Proposed (MGU + KL alignment) | 2 / 2 / 2 |" in md
    assert "| mgu_only_seed2 | data-of-mgu_only_seed2 | a VM |" in md
    assert "| proposed_seed0 | data-of-proposed_seed0 | a VM |" in md
    assert out.with_name("study_results_failures.png").read_bytes()[:4] == b"\x89PNG"


def test_a_row_without_a_kl_term_is_not_in_the_kl_table(tmp_path):
    rng = np.random.default_rng(3)
    cells = tmp_path / "cells"
    _cell(cells, "proposed_seed0", 0.5, rng, kl=0.25)
    _cell(cells, "mgu_recon_seed0", 0.5, rng, kl=0.0)
    metrics = cells / "mgu_recon_seed0" / "metrics.jsonl"  # the KL is measured, but is not in its loss
    rows = [json.loads(x) for x in metrics.read_text().splitlines()]
    metrics.write_text("\n".join(json.dumps({k: v for k, v in m.items() if k != "grad_norm_encoder_kl"}) for m in rows))
    out = tmp_path / "study_results"
    write_report(cells, out, ["proposed", "mgu_recon"], "test", draws=200)
    kl_section = out.with_suffix(".md").read_text().split("Is the KL term active")[1].split("##")[0]
    assert "| Proposed (MGU + KL alignment) |" in kl_section and "Reconstruction" not in kl_section


def test_the_papers_orderings_are_read_from_the_verdicts():
    from research.study_report import paper_reading

    assert paper_reading("act", {"verdict": "holds: better", "difference": 0.1}) == "reversed"
    assert paper_reading("act", {"verdict": "holds: worse", "difference": -0.1}) == "reproduced"
    assert paper_reading("act", {"verdict": "nominal only: worse", "difference": -0.1}) == "not settled"
    assert paper_reading("act", {"verdict": "not settled", "difference": 0.05}) == "not settled"
    assert paper_reading("act", {"verdict": "matches", "difference": 0.0}) == "not reproduced: equal within ±10"


def test_the_rule_of_study_md():
    c = {"difference": 0.02, "low": -0.05, "high": 0.08, "p_value": 0.5}
    assert verdict(c, 6) == "matches"
    assert verdict(dict(c, low=-0.15), 6) == "not settled"
    assert verdict(dict(c, difference=0.1, p_value=0.03), 6) == "nominal only: better"  # 0.05/6 < p < 0.05
    assert verdict(dict(c, difference=-0.2, p_value=0.001), 6) == "holds: worse"


def test_rows_from_two_tables_are_compared_and_a_cell_in_both_is_refused(tmp_path):
    rng = np.random.default_rng(5)
    main_cells, literal_cells = tmp_path / "table1_cells", tmp_path / "table1_literal_cells"
    for seed in range(2):
        _cell(main_cells, f"proposed_seed{seed}", 0.6, rng, kl=0.25)
        _cell(literal_cells, f"proposed_literal_seed{seed}", 0.6, rng, kl=0.0)
    record = study([main_cells, literal_cells], ["proposed", "proposed_literal"], draws=200)
    assert record["rows"]["proposed_literal"]["seeds"] == [0, 1] and record["rule"]["bonferroni_over"] == 1
    assert "proposed_literal" in record["comparisons"] and str(literal_cells) in record["cells"]
    _cell(literal_cells, "proposed_seed1", 0.6, rng)
    with pytest.raises(ValueError, match="proposed seed 1 is committed twice"):
        study([main_cells, literal_cells], ["proposed", "proposed_literal"], draws=200)
