"""Binomial confidence intervals and per-task summaries of rollout results."""

from __future__ import annotations

import math
from collections import defaultdict

Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for k successes in n trials (95 % by default; (0, 1) when n = 0)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (0.0 if k == 0 else max(0.0, centre - half), 1.0 if k == n else min(1.0, centre + half))


def summarise(results: list[dict]) -> dict:
    """Successes per task and overall, with Wilson intervals.

    Args:
        results: rollout results, each with its `task` and `success` (and an `error` if the
            policy failed in it: a failure, also counted apart).

    Returns:
        `{"tasks": {task: summary}, "overall": summary}`, a summary holding `k`, `n`, `rate`,
        `wilson95` and `errors` (rollouts that ended in a policy error).
    """
    per_task: dict[str, list[tuple[bool, bool]]] = defaultdict(list)
    for r in results:
        per_task[r["task"]].append((bool(r["success"]), "error" in r))
    out = {"tasks": {}}
    for task, outcomes in per_task.items():
        k, n = sum(s for s, _ in outcomes), len(outcomes)
        out["tasks"][task] = {"k": k, "n": n, "rate": k / n, "wilson95": wilson(k, n),
                              "errors": sum(e for _, e in outcomes)}
    out["overall"] = pooled(out["tasks"].values())
    return out


def pooled(summaries) -> dict:
    """One summary of several (per-task summaries, or one task's over training seeds): k, n and
    errors added up, the rate and the Wilson interval of the sums."""
    summaries = list(summaries)
    k, n = sum(s["k"] for s in summaries), sum(s["n"] for s in summaries)
    return {"k": k, "n": n, "rate": k / n if n else 0.0, "wilson95": wilson(k, n),
            "errors": sum(s.get("errors", 0) for s in summaries)}
