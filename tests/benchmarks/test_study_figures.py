"""The study's figures: gate means per condition and failure stages per row, drawn to PNG."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.figures.study import mean_gates, plot_failure_stages, plot_gates

PNG = b"\x89PNG\r\n\x1a\n"


def _gates(top, side, hand, steps=4, dims=2):
    return np.tile(np.array([top, side, hand])[None, :, None], (steps, 1, dims)).tolist()


def test_mean_gates_average_each_view_per_condition(tmp_path):
    results = [{"condition": "none", "gates": _gates(0.4, 0.3, 0.3)},
               {"condition": "none", "gates": _gates(0.2, 0.5, 0.3)},
               {"condition": "blank_top", "gates": _gates(0.0, 0.6, 0.4)},
               {"condition": "blank_top"}]  # no gates recorded: skipped
    means = mean_gates(results)
    np.testing.assert_allclose(means["none"], [0.3, 0.4, 0.3])
    np.testing.assert_allclose(means["blank_top"], [0.0, 0.6, 0.4])
    plot_gates(means, tmp_path / "gates.png", "proposed")
    assert (tmp_path / "gates.png").read_bytes()[:8] == PNG
    with pytest.raises(ValueError, match="no rollout recorded gate weights"):
        mean_gates([{"condition": "none"}])


def test_failure_stage_bars_count_what_they_draw(tmp_path):
    stages = {"reached": False, "grasped": False, "lifted": False, "placed": False, "released": True}
    rows = {"proposed": [{"success": True, "stages": stages}, {"success": False, "stages": stages}],
            "act": [{"success": False, "stages": dict(stages, reached=True)}]}
    counts = plot_failure_stages(rows, tmp_path / "stages.png", "failures")
    assert counts["proposed"]["never reached"] == 1 and counts["act"]["reached, not grasped"] == 1
    assert (tmp_path / "stages.png").read_bytes()[:8] == PNG
