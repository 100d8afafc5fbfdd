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
    return (max(0.0, centre - half), min(1.0, centre + half))


def summarise(results: list[dict]) -> dict:
    """Successes per task and overall, with Wilson intervals.

    Args:
        results: rollout results, each with its `task` and `success`.

    Returns:
        `{"tasks": {task: summary}, "overall": summary}`, a summary holding `k`, `n`, `rate`
        and `wilson95`.
    """
    per_task: dict[str, list[bool]] = defaultdict(list)
    for r in results:
        per_task[r["task"]].append(bool(r["success"]))
    out = {"tasks": {}}
    for task, outcomes in per_task.items():
        k, n = sum(outcomes), len(outcomes)
        out["tasks"][task] = {"k": k, "n": n, "rate": k / n, "wilson95": wilson(k, n)}
    k = sum(v["k"] for v in out["tasks"].values())
    n = sum(v["n"] for v in out["tasks"].values())
    out["overall"] = {"k": k, "n": n, "rate": k / n if n else 0.0, "wilson95": wilson(k, n)}
    return out
