"""The grasp diagnosis: the expert closes on its grasp point; the summary pairs by seed."""

from __future__ import annotations

import pytest

from research.grasp_diagnosis import probe_episode, summarise


def test_the_expert_closes_at_its_grasp_point():
    from benchmarks.protocol.agents import ExpertAgent
    from kitchen_sim.env import EnvPool
    from kitchen_sim.seeds import TUNING

    envs = EnvPool()
    try:
        record = probe_episode(ExpertAgent(), envs.get("lid_opening"), TUNING.first("lid_opening"))
    finally:
        envs.close()
    close = record["close"]
    assert record["success"] and close is not None
    assert 5 < close["step"] < 50
    assert close["planar"] < 0.01 and abs(close["height"]) < 0.02


def _pair(task, policy_close, expert_close, success=False):
    return {"policy": {"task": task, "success": success, "close": policy_close},
            "expert": {"task": task, "success": True, "close": expert_close}}


def test_the_summary_pairs_policy_and_expert_by_seed():
    expert = {"step": 20, "planar": 0.002, "height": 0.0, "waist": 0.5}
    records = [_pair("a", {"step": 23, "planar": 0.012, "height": 0.01, "waist": 0.55}, expert),
               _pair("a", {"step": 25, "planar": 0.020, "height": 0.03, "waist": 0.45}, expert, success=True),
               _pair("a", None, expert)]  # never closed: counted, not in the medians
    s = summarise(records)["a"]
    assert (s["episodes"], s["policy_closed"], s["policy_success"]) == (3, 2, 1)
    assert s["policy_planar_mm"] == pytest.approx(16.0) and s["expert_planar_mm"] == pytest.approx(2.0)
    assert s["waist_diff_mrad"] == pytest.approx(50.0) and s["step_diff"] == 4
