"""`mgu occlusion`: every trained row under every observation condition, a table and a plot."""

from __future__ import annotations

import json
from pathlib import Path

from benchmarks.conditions import condition_names
from benchmarks.paper import ROW_LABELS
from benchmarks.rollout import evaluate
from benchmarks.stats import summarise
from benchmarks.table_run import run_dir
from kitchen_sim import constants as C


def run_occlusion(args, command: str) -> int:
    conditions = args.conditions or condition_names()
    table: dict[str, dict[str, dict]] = {}
    for variant in args.variants:
        run = run_dir(args.runs, variant, 0)
        if not (run / "best").is_dir():
            print(f"skipping {variant}: no trained model in {run} (run `mgu table` first)")
            continue
        results = evaluate(f"run:{run}", C.TASK_NAMES, args.rollouts, conditions, workers=args.workers,
                           cache=args.cache)
        table[variant] = {c: summarise([r for r in results if r["condition"] == c])["overall"] for c in conditions}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"command": command, "rollouts_per_task": args.rollouts,
                                                    "conditions": conditions, "rows": table}, indent=1))
    lines = ["# Occlusion robustness\n", f"Command: `{command}`\n",
             f"Overall success over the five tasks ({args.rollouts} rollouts per task per condition), "
             "k/n with the Wilson 95 % interval.\n",
             "| Model | " + " | ".join(conditions) + " |", "|---|" + "---|" * len(conditions)]
    for variant, row in table.items():
        cells = [f"{r['k']}/{r['n']} [{100 * r['wilson95'][0]:.0f}–{100 * r['wilson95'][1]:.0f}]" for r in row.values()]
        lines.append(f"| {ROW_LABELS.get(variant, variant)} | " + " | ".join(cells) + " |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    plot_occlusion(table, conditions, out.with_suffix(".png"))
    print("\n".join(lines))
    return 0


def plot_occlusion(table: dict, conditions: list[str], path: Path) -> None:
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
