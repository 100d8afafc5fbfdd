"""`mgu occlusion`: every trained row under every observation condition, a table and a plot.

A requested row without a trained model is named on stderr with the command that trains it and
listed as missing in the results; no trained row at all is an error.
"""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

from benchmarks.conditions import condition_names
from benchmarks.paper import ROW_LABELS
from benchmarks.protocol import PROTOCOL_VERSION
from benchmarks.rollout import evaluate
from benchmarks.stats import summarise
from benchmarks.table_run import run_dir
from kitchen_sim import constants as C


def train_command(variant: str, run: Path) -> str:
    """The command that trains `variant` into `run` (the dataset is the user's to give)."""
    return f"mgu train --data DATA --variant {variant} --out {shlex.quote(str(run))}"


def run_occlusion(args, command: str) -> int:
    """Score the seed-0 run of every requested row under every condition; write and print the table.

    Writes `args.out` with the suffixes .json (the record), .md (the table) and .png (the plot).

    Args:
        args: the parsed `mgu occlusion` arguments.
        command: the command line, recorded in the outputs.

    Returns:
        The exit code, 0.

    Raises:
        ValueError: none of the requested rows has a trained model.
    """
    conditions = args.conditions or condition_names()
    runs = {variant: run_dir(args.runs, variant, 0) for variant in args.variants}
    missing = {variant: run for variant, run in runs.items() if not (run / "best").is_dir()}
    for variant, run in missing.items():
        print(f"mgu occlusion: no trained {variant} model in {run} (no best/ checkpoint); train it "
              f"with `{train_command(variant, run)}`", file=sys.stderr)
    if len(missing) == len(runs):
        raise ValueError(f"none of the requested rows ({', '.join(runs)}) has a trained model "
                         f"under {args.runs}; train them first (`mgu table --data DATA --runs "
                         f"{args.runs}`, or the `mgu train` commands above), or point --runs at "
                         "their folder")
    table: dict[str, dict[str, dict]] = {}
    for variant, run in runs.items():
        if variant in missing:
            continue
        results = evaluate(f"run:{run}", C.TASK_NAMES, args.rollouts, conditions, workers=args.workers,
                           cache=args.cache)
        table[variant] = {c: summarise([r for r in results if r["condition"] == c])["overall"] for c in conditions}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    record = {"command": command, "protocol_version": PROTOCOL_VERSION, "track": "vision",
              "rollouts_per_task": args.rollouts, "conditions": conditions,
              "rows": table, "missing": {variant: str(run) for variant, run in missing.items()}}
    out.with_suffix(".json").write_text(json.dumps(record, indent=1))
    lines = ["# Occlusion robustness\n", f"Command: `{command}`\n",
             f"Overall success over the five tasks ({args.rollouts} rollouts per task per condition), "
             "k/n with the Wilson 95 % interval.\n",
             "| Model | " + " | ".join(conditions) + " |", "|---|" + "---|" * len(conditions)]
    for variant, row in table.items():
        cells = [f"{r['k']}/{r['n']} [{100 * r['wilson95'][0]:.0f}–{100 * r['wilson95'][1]:.0f}]" for r in row.values()]
        lines.append(f"| {ROW_LABELS.get(variant, variant)} | " + " | ".join(cells) + " |")
    if missing:
        lines.append("\nMissing (no trained model): "
                     + ", ".join(f"{ROW_LABELS.get(v, v)} (`{run}`)" for v, run in missing.items()))
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    plot_occlusion(table, conditions, out.with_suffix(".png"))
    print("\n".join(lines))
    return 0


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
        lo = rates - np.array([row[c]["wilson95"][0] for c in conditions])
        hi = np.array([row[c]["wilson95"][1] for c in conditions]) - rates
        ax.bar(x + i * width, rates, width, yerr=[lo, hi], capsize=2, label=variant)
    ax.set_xticks(x + width * (len(table) - 1) / 2, conditions, rotation=30, ha="right")
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, ncol=4)
    ax.set_title("Success under observation conditions (Wilson 95 % intervals)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
