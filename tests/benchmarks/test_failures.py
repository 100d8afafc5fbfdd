"""Failure stages: each failed rollout is put at the stage after the furthest it got through."""

from __future__ import annotations

from benchmarks.protocol.failures import STAGE_LABELS, failure_counts, failure_stage


def _result(success=False, **flags):
    stages = {"reached": False, "grasped": False, "lifted": False, "placed": False, "released": True}
    stages.update(flags)
    return {"success": success, "stages": stages}


def test_each_failure_is_placed_at_its_first_missing_stage():
    assert failure_stage(_result()) == "never reached"
    assert failure_stage(_result(reached=True)) == "reached, not grasped"
    assert failure_stage(_result(reached=True, grasped=True)) == "grasped, not lifted"
    assert failure_stage(_result(reached=True, grasped=True, lifted=True)) == "lifted, not placed"
    assert failure_stage(_result(reached=True, grasped=True, lifted=True, placed=True)) == \
        "placed, not released or not at rest"
    assert failure_stage(_result(success=True, reached=True, grasped=True, lifted=True, placed=True)) is None


def test_a_later_stage_counts_without_the_earlier_flags():
    # both pads on the object, the tool point never within 2 cm of the grasp point: a grasp
    assert failure_stage(_result(grasped=True)) == "grasped, not lifted"
    assert failure_stage(_result(grasped=True, lifted=True)) == "lifted, not placed"
    # pushed to the goal without a lift: not placed (success needs the lift)
    assert failure_stage(_result(reached=True, grasped=True, placed=True)) == "grasped, not lifted"
    assert failure_stage(_result(placed=True)) == "never reached"


def test_counts_cover_every_stage_and_skip_successes():
    results = [_result(), _result(), _result(reached=True), _result(success=True)]
    counts = failure_counts(results)
    assert list(counts) == list(STAGE_LABELS)
    assert counts["never reached"] == 2 and counts["reached, not grasped"] == 1
    assert sum(counts.values()) == 3
