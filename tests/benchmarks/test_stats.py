"""Wilson score intervals and per-task summaries."""

from __future__ import annotations

import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.protocol.stats import summarise, wilson


@pytest.mark.parametrize("k, n, lo, hi", [
    (5, 10, 0.237, 0.763),
    (10, 10, 0.722, 1.0),
    (0, 10, 0.0, 0.278),
    (98, 100, 0.930, 0.995),
])
def test_wilson_interval(k, n, lo, hi):
    low, high = wilson(k, n)
    assert low == pytest.approx(lo, abs=1e-3)
    assert high == pytest.approx(hi, abs=1e-3)


def test_wilson_without_trials_is_uninformative():
    assert wilson(0, 0) == (0.0, 1.0)


def test_summarise_counts_per_task_and_overall():
    results = [{"task": "a", "success": True}, {"task": "a", "success": False},
               {"task": "b", "success": True}]
    s = summarise(results)
    a = s["tasks"]["a"]
    assert a["k"] == 1 and a["n"] == 2 and a["rate"] == 0.5
    assert s["tasks"]["a"]["wilson95"] == wilson(1, 2)
    assert s["overall"]["k"] == 2 and s["overall"]["n"] == 3


def test_the_interval_touches_the_rate_exactly_at_none_and_at_all():
    from benchmarks.protocol.stats import wilson

    assert wilson(0, 50)[0] == 0.0 and wilson(50, 50)[1] == 1.0  # no rounding past the rate (plots' error bars)
