"""Where a failed rollout stopped: the stage after the furthest one it got through."""

from __future__ import annotations

from collections import Counter

# (label, the stage flag that must hold to get past it), in the order a task goes through them
FAILURE_STAGES = (
    ("never reached", "reached"),
    ("reached, not grasped", "grasped"),
    ("grasped, not lifted", "lifted"),
    ("lifted, not placed", "placed"),
    ("placed, not released or not at rest", None),
)
STAGE_LABELS = tuple(label for label, _ in FAILURE_STAGES)


def failure_stage(result: dict) -> str | None:
    """The label of the stage a failed rollout stopped at, None for a success.

    The stage after the furthest it passed, not the first flag it lacks: a later stage implies
    the earlier ones. A grasp (both pads on the object) counts although the tool point never came
    within `REACH_RADIUS` of the grasp point (a lid held by its rim, a pan off its handle's
    centre); `placed` counts only after `lifted` (an object pushed to its goal is not placed, as
    success needs the lift).

    Args:
        result: a rollout result of `benchmarks.protocol.rollout`, with `success` and `stages` (the
            latched `reached`, `grasped`, `lifted` and the final `placed`, `released`).

    Raises:
        KeyError: the result has no `stages` (made by a version that did not record them).
    """
    if result["success"]:
        return None
    stages = result["stages"]
    passed = -1  # index into FAILURE_STAGES of the furthest stage got through
    for i, (_, flag) in enumerate(FAILURE_STAGES[:-1]):
        if stages.get(flag, False) and (flag != "placed" or stages.get("lifted", False)):
            passed = i
    return STAGE_LABELS[passed + 1]


def failure_counts(results: list[dict]) -> dict[str, int]:
    """How many failures stopped at each stage (every label present, in task order)."""
    counts = Counter(failure_stage(r) for r in results)
    return {label: counts.get(label, 0) for label in STAGE_LABELS}
