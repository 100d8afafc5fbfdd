"""Where a failed rollout stopped: the first stage of the task it never got through."""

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

    Args:
        result: a rollout result of `benchmarks.rollout`, with `success` and `stages` (the
            latched `reached`, `grasped`, `lifted` and the final `placed`, `released`).

    Raises:
        KeyError: the result has no `stages` (made by a version that did not record them).
    """
    if result["success"]:
        return None
    stages = result["stages"]
    for label, flag in FAILURE_STAGES:
        if flag is None or not stages.get(flag, False):
            return label
    raise AssertionError("unreachable: the last stage has no flag")


def failure_counts(results: list[dict]) -> dict[str, int]:
    """How many failures stopped at each stage (every label present, in task order)."""
    counts = Counter(failure_stage(r) for r in results)
    return {label: counts.get(label, 0) for label in STAGE_LABELS}
