"""`mgu robustness`: every trained row under the named visual conditions, a table and a plot.

The conditions (`benchmarks.protocol.conditions.VISUAL_CONDITIONS`: cameras turned or moved, light, colours,
distractors, each at several sizes) are pure functions of the rollout seed, so every model meets
the very same perturbed episodes; `none` is scored beside them as the nominal reference. A
requested row without a trained model is named on stderr with the command that trains it, as in
`mgu occlusion`.
"""

from __future__ import annotations

import json
from pathlib import Path

from benchmarks.protocol.conditions import VISUAL_CONDITIONS, visual_condition_names
from benchmarks.study.scoring import ScoringRequest, cell, missing_line, rollout_engine, row_label, score_rows, scoring_record
from kitchen_sim.dataset import atomic_write_text


def run_robustness(args: ScoringRequest, command: str) -> int:
    """Score the trained runs of every requested row nominally and under every visual condition.

    Writes `args.out` with the suffixes .json (the record), .md (the table) and .png (the plot).

    Returns:
        The exit code, 0.

    Raises:
        ValueError: none of the requested rows has a trained model.
    """
    conditions = list(dict.fromkeys(["none", *(args.conditions or visual_condition_names())]))
    with rollout_engine(args) as engine:
        table, missing = score_rows(args, conditions, "robustness", engine=engine)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    sizes = {c: {"family": v.family, "size": v.size, "unit": v.unit}
             for c, v in VISUAL_CONDITIONS.items() if c in conditions}
    record = {**scoring_record(command, args, conditions, table, missing), "sizes": sizes}
    atomic_write_text(out.with_suffix(".json"), json.dumps(record, indent=1))
    labels = [row_label(v) for v in table]
    lines = ["# Robustness to visual change\n", f"Command: `{command}`\n",
             f"Overall success over the five tasks ({args.rollouts} rollouts per task per condition, the same "
             "evaluation seeds and the same perturbation of each seed for every model), k/n with the Wilson 95 % "
             "interval.\n",
             "| Condition | " + " | ".join(labels) + " |", "|---|" + "---|" * len(labels)]
    lines += [f"| {c} | " + " | ".join(cell(table[v][c]) for v in table) + " |" for c in conditions]
    lines += missing_line(missing)
    atomic_write_text(out.with_suffix(".md"), "\n".join(lines) + "\n")
    plot_robustness(table, sizes, out.with_suffix(".png"))
    print("\n".join(lines))
    return 0


def plot_robustness(table: dict, sizes: dict, path: Path, styles: dict | None = None) -> None:
    """Success against perturbation size, one panel per family, one line per row (size 0: `none`),
    with Wilson 95 % intervals, into `path`; `styles` may give a line's matplotlib keywords by its key."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    families = list(dict.fromkeys(s["family"] for s in sizes.values())) or ["none"]
    fig, axes = plt.subplots(1, len(families), figsize=(3.2 * len(families), 3.2), sharey=True, squeeze=False)
    for ax, family in zip(axes[0], families, strict=True):
        names = [c for c, s in sizes.items() if s["family"] == family]
        unit = sizes[names[0]]["unit"] if names else ""
        for variant, row in table.items():
            xs = [0.0, *(sizes[c]["size"] for c in names)]
            points = [row["none"], *(row[c] for c in names)]
            rates = [p["rate"] for p in points]
            err = [[r - p["wilson95"][0] for r, p in zip(rates, points, strict=True)],
                   [p["wilson95"][1] - r for r, p in zip(rates, points, strict=True)]]
            ax.errorbar(xs, rates, yerr=err, marker="o", capsize=2, label=row_label(variant),
                        **(styles or {}).get(variant, {}))
        ax.set_title(family.replace("_", " "))
        ax.set_xlabel(f"size ({unit})" if unit else "count")
        ax.set_ylim(0, 1.05)
    axes[0][0].set_ylabel("success rate")
    axes[0][-1].legend(fontsize=6)
    fig.suptitle("Success against the size of a visual change (Wilson 95 % intervals)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
