"""`mgu occlusion`: every trained row under every observation condition, a table and a plot.

The rows are scored as `mgu robustness` scores them (`benchmarks.study.scoring`); this module
adds what the gate does when a camera is lost.
"""

from __future__ import annotations

import json
from pathlib import Path

from benchmarks.figures.study import plot_gates
from benchmarks.protocol.conditions import condition_names
from benchmarks.study.paper import ROW_LABELS
from benchmarks.study.scoring import ScoringRequest, cell, missing_line, rollout_engine, row_label, score_rows, scoring_record
from kitchen_sim import constants as C
from kitchen_sim.dataset import atomic_write_text


def run_occlusion(args: ScoringRequest, command: str) -> int:
    """Score the trained runs of every requested row under every condition; write and print the table.

    Writes `args.out` with the suffixes .json (the record, with the mean gate weights), .md (the
    table) and .png (the plot), and `OUT_gates_<row>.png` for each row with a gate.

    Args:
        args: what to score.
        command: the command line, recorded in the outputs.

    Returns:
        The exit code, 0.

    Raises:
        ValueError: none of the requested rows has a trained model.
    """
    conditions = args.conditions or condition_names()
    gates: dict[str, dict] = {}
    with rollout_engine(args) as engine:
        table, missing = score_rows(args, conditions, "occlusion", gates, engine)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    record = dict(scoring_record(command, args, conditions, table, missing), gates=gates)
    atomic_write_text(out.with_suffix(".json"), json.dumps(record, indent=1))
    for variant, by_condition in gates.items():  # what the gate does when a camera is lost
        plot_gates(by_condition, out.with_name(f"{out.stem}_gates_{variant}.png"),
                   f"{ROW_LABELS.get(variant, variant)}: mean gate weight per view")
    lines = ["# Occlusion robustness\n", f"Command: `{command}`\n",
             f"Overall success over the five tasks ({args.rollouts} rollouts per task per condition and "
             f"training seed, {args.train_seeds} training seed(s) pooled), k/n with the Wilson "
             "95 % interval, and each seed's rate where there are several.\n",
             "| Model | " + " | ".join(conditions) + " |", "|---|" + "---|" * len(conditions)]
    for variant, row in table.items():
        lines.append(f"| {row_label(variant)} | " + " | ".join(cell(r) for r in row.values()) + " |")
    lines += gate_lines(gates)
    lines += missing_line(missing, "no committed occlusion rollouts" if args.cells else "no trained model")
    atomic_write_text(out.with_suffix(".md"), "\n".join(lines) + "\n")
    plot_occlusion(table, conditions, out.with_suffix(".png"))
    print("\n".join(lines))
    return 0


def gate_lines(gates: dict[str, dict[str, list[float]]]) -> list[str]:
    """A Markdown table of each gated row's mean weight per view under `none` and with each
    camera blanked, and how much the blanked view's own weight changed: whether the gate turns
    away from a lost view (empty when no row has a gate)."""
    blanked = {cam: f"blank_{cam}" for cam in C.CAMERAS}
    rows = {v: g for v, g in gates.items() if "none" in g and all(c in g for c in blanked.values())}
    if not rows:
        return []
    cams = " / ".join(C.CAMERAS)
    lines = ["", "## What the gate does when a camera is lost\n",
             f"Mean gate weight per view ({cams}) over every step of every rollout, then the blanked view's own "
             "weight minus its weight under `none` (a gate that turns away from a lost view lowers it).\n",
             "| Model | none | " + " | ".join(blanked.values()) + " | blanked view's change |",
             "|---|---|" + "---|" * len(blanked) + "---|"]
    for variant, g in rows.items():
        weights = [" / ".join(f"{w:.2f}" for w in g[c]) for c in ("none", *blanked.values())]
        change = " / ".join(f"{g[c][v] - g['none'][v]:+.2f}" for v, c in enumerate(blanked.values()))
        lines.append(f"| {ROW_LABELS.get(variant, variant)} | " + " | ".join(weights) + f" | {change} |")
    return lines


def plot_occlusion(table: dict, conditions: list[str], path: Path) -> None:
    """Each row's success rate per condition as bars with Wilson 95 % intervals, into `path`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(max(8, len(conditions) * 1.1), 4))
    width = 0.8 / max(1, len(table))
    x = np.arange(len(conditions))
    for i, (variant, row) in enumerate(table.items()):
        rates = np.array([row[c]["rate"] for c in conditions])
        # clipped at 0: at k = 0 (or k = n) the Wilson bound lies a rounding error past the rate
        lo = np.clip(rates - np.array([row[c]["wilson95"][0] for c in conditions]), 0, None)
        hi = np.clip(np.array([row[c]["wilson95"][1] for c in conditions]) - rates, 0, None)
        ax.bar(x + i * width, rates, width, yerr=[lo, hi], capsize=2, label=row_label(variant))
    ax.set_xticks(x + width * (len(table) - 1) / 2, conditions, rotation=30, ha="right")
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, ncol=4)
    ax.set_title("Success under observation conditions (Wilson 95 % intervals)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
