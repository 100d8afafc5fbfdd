"""The placement probe: the target's final error against the goal's offset from nominal."""

from __future__ import annotations

import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (selects MUJOCO_GL before mujoco is imported)
from research.placement import fit, main, probe


def _rows(offsets, errors, lifted=True):
    return [{"task": "t", "seed": i, "success": False, "lifted": lifted, "goal_offset": list(o), "error": list(e)}
            for i, (o, e) in enumerate(zip(offsets, errors, strict=True))]


def test_a_policy_that_ignores_the_goal_has_slope_minus_one_and_one_that_follows_it_zero():
    rng = np.random.default_rng(0)
    offsets = rng.uniform(-0.025, 0.025, (12, 2))
    ignores = fit(_rows(offsets, -offsets + 0.003))
    assert ignores["slope"] == [-1.0, -1.0] and ignores["bias_m"] == [0.003, 0.003]
    follows = fit(_rows(offsets, np.zeros_like(offsets)))
    assert follows["slope"] == [0.0, 0.0] and follows["median_error_m"] == 0.0
    half = fit(_rows(offsets, -0.5 * offsets))
    assert half["slope"] == [-0.5, -0.5]


def test_no_slope_where_the_goal_barely_moves_or_too_few_episodes_lifted():
    offsets = np.array([[0.0, 0.01 * k] for k in range(-2, 3)])
    still_x = fit(_rows(offsets, np.full((5, 2), 0.002)))
    assert still_x["slope"][0] is None and still_x["slope"][1] == 0.0 and still_x["bias_m"][0] == 0.002
    few = fit(_rows(offsets[:5], offsets[:5], lifted=False) + _rows(offsets[:2], offsets[:2]))
    assert few["lifted"] == 2 and few["slope"] == [None, None] and few["episodes"] == 7


def test_the_expert_puts_the_lid_where_the_pan_is():
    rows = probe("expert", ["lid_closing"], 3)
    assert len(rows) == 3 and all(r["success"] and r["lifted"] for r in rows)
    assert max(np.hypot(*r["error"]) for r in rows) < 0.01
    assert max(np.hypot(*r["goal_offset"]) for r in rows) > 0.005, "the pan moved: the probe can tell"


def test_the_command_line_writes_both_files_and_refuses_too_few_rollouts(tmp_path):
    main(["expert", "--tasks", "lid_closing", "--rollouts", "3", "--out", str(tmp_path / "p")])
    assert "| lid_closing | 3/3 | 3 |" in (tmp_path / "p.md").read_text() and (tmp_path / "p.json").is_file()
    with pytest.raises(SystemExit):
        main(["expert", "--rollouts", "2", "--out", str(tmp_path / "q")])
    with pytest.raises(SystemExit, match="holds no checkpoint"):
        main([str(tmp_path / "nothing"), "--out", str(tmp_path / "r")])
