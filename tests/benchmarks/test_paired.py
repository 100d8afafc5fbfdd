"""The paired two-level bootstrap: pairing, both sources of noise, and bad input."""

from __future__ import annotations

import pytest

from benchmarks.protocol.paired import outcomes_of, paired_bootstrap

EPISODES = [("lid_opening", s) for s in range(40)]


def _row(*per_seed):
    """One training seed per argument: the set of episode indices it solves."""
    return {seed: {e: i in solved for i, e in enumerate(EPISODES)} for seed, solved in enumerate(per_seed)}


def test_a_row_against_itself_differs_by_nothing():
    row = _row(set(range(0, 40, 2)), set(range(0, 40, 3)))
    result = paired_bootstrap(row, row, draws=2000)
    assert result["difference"] == 0.0
    assert result["low"] < 0 < result["high"] and result["p_value"] > 0.5


def test_a_clearly_better_row_is_significant():
    better = _row(set(range(30)), set(range(31)), set(range(29)))
    worse = _row(set(range(10)), set(range(12)), set(range(9)))
    result = paired_bootstrap(better, worse, draws=2000)
    assert result["difference"] == pytest.approx((90 - 31) / 120)
    assert result["low"] > 0.3 and result["p_value"] == pytest.approx(1 / 2000)
    assert paired_bootstrap(better, worse, draws=2000) == result  # seeded: repeatable


def test_pairing_shows_a_shared_gain_and_training_seed_noise_widens_the_interval():
    hard_easy = set(range(20))  # the same 20 easy episodes for every model
    extra = set(range(20, 28))
    better = _row(hard_easy | extra, hard_easy | extra)
    reference = _row(hard_easy, hard_easy)
    tight = paired_bootstrap(better, reference, draws=2000)
    assert tight["low"] > 0  # +20 points on shared episodes, seen through the pairing
    swinging = _row(set(range(40)), set())  # one seed solves all, the other nothing: mean 0.5
    wide = paired_bootstrap(swinging, reference, draws=2000)
    assert wide["difference"] == 0.0 and wide["high"] - wide["low"] > 0.5


def test_rows_that_are_not_paired_are_refused():
    row = _row(set(range(5)))
    other = {0: {("lid_opening", 1000 + i): True for i in range(40)}}
    with pytest.raises(ValueError, match="share no .* episode"):
        paired_bootstrap(row, other)
    partial = {0: row[0], 1: {e: True for e in EPISODES[:-1]}}
    with pytest.raises(ValueError, match="training seed 1 has no rollout for 1 of the paired"):
        paired_bootstrap(partial, row)
    with pytest.raises(ValueError, match="at least one training seed"):
        paired_bootstrap({}, row)


def test_outcomes_of_rollout_results():
    results = {0: [{"task": "lid_opening", "seed": 7, "success": True},
                   {"task": "ball_transport", "seed": 7, "success": False}]}
    assert outcomes_of(results) == {0: {("lid_opening", 7): True, ("ball_transport", 7): False}}
