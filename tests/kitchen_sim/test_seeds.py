"""The seed registry: every range disjoint from every other, bounded, and the CLI's list from it."""

from __future__ import annotations

import pytest

from kitchen_sim import TASK_NAMES, seeds
from kitchen_sim.seeds import DEMO, EVALUATION, RANGES, SELECTION, TUNING


def _block(r, task):
    return set(range(r.first(task), r.first(task) + r.capacity))


def test_every_block_of_every_range_and_task_is_disjoint():
    blocks = [(r.name, t, _block(r, t)) for r in RANGES.values() for t in TASK_NAMES]
    for i, (name_a, task_a, a) in enumerate(blocks):
        for name_b, task_b, b in blocks[i + 1:]:
            assert not a & b, f"{name_a}/{task_a} overlaps {name_b}/{task_b}"


def test_ranges_sit_where_the_design_says():
    assert max(max(_block(DEMO, t)) for t in TASK_NAMES) < 1_000_000
    assert min(min(_block(EVALUATION, t)) for t in TASK_NAMES) == 1_000_000
    assert min(min(_block(r, t)) for r in (SELECTION, TUNING) for t in TASK_NAMES) >= 2_000_000
    assert EVALUATION.seeds("pan_transport", 2) == [1_010_000, 1_010_001]
    assert TUNING.seeds("lid_opening", 1) == [2_001_000]


@pytest.mark.parametrize("r", list(RANGES.values()), ids=list(RANGES))
def test_asking_for_more_seeds_than_a_range_holds_is_an_error(r):
    assert len(r.seeds("ball_transport", r.capacity)) == r.capacity
    with pytest.raises(ValueError, match=f"{r.capacity} per task"):
        r.seeds("ball_transport", r.capacity + 1)
    with pytest.raises(ValueError, match="per task"):
        r.seeds("ball_transport", 2, skip=r.capacity - 1)
    with pytest.raises(ValueError, match=">= 0"):
        r.seeds("ball_transport", -3)


def test_range_of_names_the_range_and_unknowns_are_errors():
    assert seeds.range_of("lid_closing", EVALUATION.first("lid_closing") + 5) == "evaluation"
    assert seeds.range_of("lid_closing", SELECTION.first("lid_closing") + 999) == "selection"
    assert seeds.range_of("lid_closing", SELECTION.first("lid_closing") + 1000) == "tuning"
    assert seeds.range_of("lid_closing", 5_000_000) is None
    with pytest.raises(ValueError, match="valid: demo, evaluation"):
        seeds.seed_range("test")
    with pytest.raises(ValueError, match="unknown task"):
        DEMO.seeds("dishes", 1)


def test_the_cli_offers_the_rollout_ranges_with_their_help():
    from benchmarks.cli.main import build_parser

    eval_parser = build_parser()._subparsers._group_actions[0].choices["eval"]
    action = next(a for a in eval_parser._actions if a.dest == "seed_range")
    assert tuple(action.choices) == seeds.ROLLOUT_RANGES
    assert all(seeds.seed_range(r).help for r in seeds.ROLLOUT_RANGES)
