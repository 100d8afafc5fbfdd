"""The grasp diagnosis: the expert closes on its grasp point; the summary pairs by seed."""

from __future__ import annotations

import numpy as np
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


def test_an_offset_splits_into_reach_and_aim():
    from research.grasp_diagnosis import reach_and_aim

    grasp = np.array([0.3, 0.3])  # 45 degrees to the left of straight ahead
    radial, tangential = reach_and_aim(np.array([0.01, 0.01]), grasp)  # 1.4 cm too far out
    assert radial == pytest.approx(0.01 * 2**0.5) and tangential == pytest.approx(0.0)
    radial, tangential = reach_and_aim(np.array([-0.01, 0.01]), grasp)  # turned 1.4 cm anticlockwise
    assert radial == pytest.approx(0.0) and tangential == pytest.approx(0.01 * 2**0.5)


def test_the_summary_splits_the_policys_successes_from_its_misses():
    expert = {"step": 20, "planar": 0.002, "radial": 0.0, "tangential": 0.002, "height": 0.0, "waist": 0.5}
    hit = {"step": 21, "planar": 0.004, "radial": 0.004, "tangential": 0.0, "height": 0.0, "waist": 0.5}
    miss = {"step": 22, "planar": 0.025, "radial": 0.007, "tangential": -0.024, "height": 0.0, "waist": 0.6}
    s = summarise([_pair("a", hit, expert, success=True), _pair("a", miss, expert), _pair("a", miss, None)])["a"]
    assert s["policy_planar_mm_success"] == pytest.approx(4.0) and s["policy_planar_mm_miss"] == pytest.approx(25.0)
    assert s["policy_radial_mm_miss"] == pytest.approx(7.0) and s["policy_tangential_mm_miss"] == pytest.approx(24.0)


def test_the_close_step_slope_tells_closing_by_the_clock_from_closing_at_the_target():
    from research.grasp_diagnosis import close_step_slope

    def closes(policy_steps, expert_steps):
        return [({"step": p}, {"step": e}) for p, e in zip(policy_steps, expert_steps, strict=True)]

    assert close_step_slope(closes([16, 21, 26], [15, 20, 25])) == pytest.approx(1.0)  # at the target, a step late
    assert close_step_slope(closes([17, 17, 17], [15, 20, 25])) == pytest.approx(0.0)  # by the clock
    assert close_step_slope(closes([17, 18], [15, 25])) is None  # too few seeds to say
    assert close_step_slope(closes([17, 18, 19], [20, 20, 20])) is None  # the expert gives no spread
