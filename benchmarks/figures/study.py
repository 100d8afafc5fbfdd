"""Figures of the multi-seed study: failures by stage per row (stacked bars) and the mean gate
weight per view under each observation condition (what the gate does when a camera is lost)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from benchmarks.protocol.failures import STAGE_LABELS, failure_counts
from kitchen_sim import constants as C

STAGE_COLOURS = ("#4c4c4c", "#d62728", "#ff7f0e", "#bcbd22", "#1f77b4")
VIEW_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c")


def gate_mean(result: dict) -> np.ndarray | None:
    """One rollout's gate weight per view averaged over steps and dimensions, ``(V,)``: from its
    `gates` ``(T, V, D)``, else its committed `gate_mean`; None when it has neither."""
    if result.get("gates"):
        return np.asarray(result["gates"]).mean(axis=(0, 2))
    return np.asarray(result["gate_mean"]) if result.get("gate_mean") else None


def mean_gates(results: Sequence[dict]) -> dict[str, np.ndarray]:
    """Per condition, the gate weight of each view averaged over steps, dimensions and rollouts
    (``(V,)``, in `C.CAMERAS` order); a rollout's `gates` ``(T, V, D)`` or, in a committed table
    cell, its `gate_mean` ``(V,)``; rollouts without either are skipped.

    Raises:
        ValueError: no rollout has gates (not an MGU-family policy, or results slimmed of them).
    """
    sums: dict[str, list[np.ndarray]] = {}
    for r in results:
        mean = gate_mean(r)
        if mean is not None:
            sums.setdefault(r["condition"], []).append(mean)
    if not sums:
        raise ValueError("no rollout recorded gate weights: give an MGU-family policy's full results "
                         "(from `benchmarks.protocol.rollout.evaluate`, not a slimmed results file)")
    return {c: np.mean(v, axis=0) for c, v in sums.items()}


def plot_gates(gates: Mapping[str, Sequence[float]], path: Path, title: str) -> None:
    """Grouped bars: one group per condition, one bar per view's mean gate weight (`C.CAMERAS` order)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    conditions = list(gates)
    x = np.arange(len(conditions))
    width = 0.8 / len(C.CAMERAS)
    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(conditions)), 4))
    for v, cam in enumerate(C.CAMERAS):
        ax.bar(x + (v - 1) * width, [gates[c][v] for c in conditions], width, label=cam, color=VIEW_COLOURS[v])
    ax.set_xticks(x, conditions, rotation=30, ha="right")
    ax.set_ylabel("mean gate weight")
    ax.set_title(title)
    ax.legend(title="view")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_failure_stages(results_per_row: Mapping[str, Sequence[dict]], path: Path, title: str) -> dict:
    """Stacked bars: per row, its failures split by the stage they stopped at (share of all its
    rollouts, so the bar's height is the failure rate). Returns the counts it drew."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    counts = {row: failure_counts(results) for row, results in results_per_row.items()}
    totals = {row: len(results) for row, results in results_per_row.items()}
    rows = list(counts)
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(rows)), 4.5))
    bottom = np.zeros(len(rows))
    for label, colour in zip(STAGE_LABELS, STAGE_COLOURS, strict=True):
        share = np.array([counts[r][label] / max(totals[r], 1) for r in rows])
        ax.bar(rows, share, bottom=bottom, label=label, color=colour)
        bottom += share
    ax.set_ylabel("share of rollouts that failed")
    ax.set_ylim(0, 1)
    ax.set_title(title)
    ax.set_xticks(np.arange(len(rows)), rows, rotation=30, ha="right")  # long row names end at their bar
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return counts
