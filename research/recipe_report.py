"""The recipe study's table: every finished cell of `results/recipe/` with its tuning score,
failure stages, KL diagnostics, object/arm gains (where probed) and whether its KL reading passes
the rule of results/recipe.md."""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from benchmarks.protocol.failures import STAGE_LABELS, failure_counts
from benchmarks.protocol.stats import wilson

MARKER = "## Cells"
REFERENCE = "mgu_only"  # the cell without a KL term that the KL readings are compared with
ACTIVE_FRACTION = 0.10  # rule 1: share of steps below alpha ...
ACTIVE_GRAD_RATIO = 0.1  # ... or KL gradient over action gradient on the encoders
VAL_ACTION_SLACK = 1.2  # rule 2: final val action loss at most this times the reference's


def read_cell(folder: Path) -> dict:
    """One finished cell (a folder written by scripts/recipe_study.sh) as a flat record.

    Raises:
        FileNotFoundError: a file the script copies is missing (an unfinished cell).
    """
    metrics = [json.loads(x) for x in (folder / "metrics.jsonl").read_text().splitlines() if x.strip()]
    summary = json.loads((folder / "summary.json").read_text())
    tuning = json.loads((folder / "tuning.json").read_text())
    val = json.loads((folder / "val_diagnostics.json").read_text())
    command = json.loads((folder / "train_command.json").read_text())["command"]
    gains = read_gains(folder)  # `research.sensitivity`, where the cell was probed
    overall = tuning["summary"]["overall"]
    return {
        "cell": folder.name, "command": command, "variant": summary["variant"],
        "epochs": summary["epochs"], "train_minutes": summary["train_seconds"] / 60,
        "k": overall["k"], "n": overall["n"],
        "tasks": {t: (s["k"], s["n"]) for t, s in tuning["summary"]["tasks"].items()},
        "failures": failure_counts(tuning["rollouts"]),
        **kl_activity(metrics),
        "val_action": val.get("action"), "view_gap": val.get("view_gap_relative_median"),
        "selection_curve": [(r["epoch"], r["success_rate"]) for r in metrics if "success_rate" in r],
        "uses_kl": summary["config"].get("use_kl", False),
        "normalisation": summary["config"].get("action_normalisation", "global"),
        "object_gain": gains.get("object_gain"), "arm_gain": gains.get("arm_gain"),
    }


def kl_activity(metrics: list[dict]) -> dict[str, float | None]:
    """Is a run's KL term active: over the second half of its epochs (`metrics.jsonl` records),
    the median share of (sample, step) pairs below alpha (`below_alpha`) and the median ratio of
    the KL term's gradient norm on the encoders to the action term's (`grad_ratio`); None where
    the run has no KL term."""
    second_half = [r for r in metrics if r["epoch"] > len(metrics) // 2]
    return {"below_alpha": _median(second_half, lambda r: r.get("kl_below_alpha_fraction")),
            "grad_ratio": _median(second_half, _grad_ratio)}


def _grad_ratio(record: dict) -> float | None:
    kl, action = record.get("grad_norm_encoder_kl"), record.get("grad_norm_encoder_action")
    return kl / action if kl is not None and action else None


def _median(records: list[dict], value) -> float | None:
    values = [v for v in map(value, records) if v is not None]
    return statistics.median(values) if values else None


def qualifies(cell: dict, reference: dict | None) -> tuple[bool | None, str]:
    """Whether a KL cell passes rules 1-3 of results/recipe.md, and why (None: not a KL cell,
    or no reference cell yet)."""
    if not cell["uses_kl"]:
        return None, "no KL term"
    if cell["normalisation"] != "global":  # its losses are in other units: rule 2 cannot compare them
        return None, f"{cell['normalisation']} action units, not compared"
    active = ((cell["below_alpha"] or 0) >= ACTIVE_FRACTION
              or (cell["grad_ratio"] or 0) >= ACTIVE_GRAD_RATIO)
    if reference is None:
        return None, "active" if active else "inert"
    reasons = [] if active else ["inert"]
    if cell["val_action"] > VAL_ACTION_SLACK * reference["val_action"]:
        reasons.append(f"val action > {VAL_ACTION_SLACK} x {REFERENCE}")
    if not cell["view_gap"] < reference["view_gap"]:
        reasons.append(f"view gap not below {REFERENCE}")
    return not reasons, "; ".join(reasons) or "active, val action within bound, view gap below " + REFERENCE


def _fmt(value: float | None, spec: str) -> str:
    return "–" if value is None else format(value, spec)


def cells_markdown(cells: list[dict]) -> str:
    """The table of cells, the failure stages and the commands, as Markdown."""
    reference = next((c for c in cells if c["cell"] == REFERENCE), None)
    lines = ["| cell | tuning success | Wilson 95 % | steps < alpha (2nd half) | KL/action grad | "
             "val action | view gap (rel.) | rule 1-3 | object gain | arm gain | train min |", "|---" * 11 + "|"]
    for c in cells:
        lo, hi = wilson(c["k"], c["n"])
        ok, why = qualifies(c, reference)
        verdict = "–" if ok is None else ("passes" if ok else "fails")
        lines.append(f"| `{c['cell']}` | {c['k']}/{c['n']} ({100 * c['k'] / c['n']:.0f} %) | "
                     f"[{100 * lo:.0f}, {100 * hi:.0f}] | {_fmt(c['below_alpha'], '.2f')} | "
                     f"{_fmt(c['grad_ratio'], '.3f')} | {_fmt(c['val_action'], '.4f')} | "
                     f"{_fmt(c['view_gap'], '.3f')} | {verdict} ({why}) | {_fmt(c['object_gain'], '.2f')} | "
                     f"{_fmt(c['arm_gain'], '.2f')} | {c['train_minutes']:.0f} |")
    tasks = list(cells[0]["tasks"]) if cells else []
    lines += ["", "Per task (successes / rollouts) and failures by the stage they stopped at:", "",
              "| cell | " + " | ".join(tasks) + " | " + " | ".join(STAGE_LABELS) + " |",
              "|---" * (1 + len(tasks) + len(STAGE_LABELS)) + "|"]
    for c in cells:
        per_task = " | ".join(f"{k}/{n}" for k, n in (c["tasks"].get(t, (0, 0)) for t in tasks))
        lines.append(f"| `{c['cell']}` | {per_task} | " + " | ".join(str(c["failures"][s]) for s in STAGE_LABELS) + " |")
    lines += ["", "Selection-seed success during training (2 rollouts per task, recorded, not used):", ""]
    lines += [f"- `{c['cell']}`: " + ", ".join(f"{e}: {r:.1f}" for e, r in c["selection_curve"]) for c in cells]
    lines += ["", "Commands (each then `mgu eval --run RUN --seed-range tuning --rollouts 20 "
              "--workers 2 --out RUN/tuning.json`):", ""]
    lines += [f"- `{c['cell']}`: `{c['command']}`" for c in cells]
    return "\n".join(lines) + "\n"


def _floor_line(root: Path) -> str:
    """The blind floor on the same tuning seeds (`<root>_floor.json`, `mgu eval --policy
    examples/mean_replay.py:MeanReplay ...`), as a sentence; empty if it was not scored."""
    path = root.with_name(root.name + "_floor.json")
    if not path.is_file():
        return ""
    floor = json.loads(path.read_text())
    k, n = floor["summary"]["overall"]["k"], floor["summary"]["overall"]["n"]
    lo, hi = wilson(k, n)
    return (f"**Floor**: the mean demonstration replayed open loop, blind to the images, scores {k}/{n} "
            f"({100 * k / n:.0f} %, [{100 * lo:.0f}, {100 * hi:.0f}]) on the same tuning seeds "
            f"(`{floor['command']}`, {path.name}).\n\n")


def finished_cells(root: Path, result: str) -> list[Path]:
    """The cell folders under `root` that hold their `result` file (a study script's finished cells)."""
    return [p for p in sorted(root.iterdir()) if p.is_dir() and (p / result).is_file() and not p.name.endswith(".tmp")]


def read_gains(folder: Path) -> dict[str, float]:
    """The overall median gains of a cell's `sensitivity.json` (written by `research.sensitivity`;
    empty where the cell was not probed)."""
    probed = folder / "sensitivity.json"
    return json.loads(probed.read_text())["summary"]["all"] if probed.is_file() else {}


def put_under_marker(report: Path, body: str, marker: str = MARKER) -> None:
    """Replace what follows the `marker` heading of `report` (the text written before the runs
    stays) with `body`.

    Raises:
        ValueError: `report` has no `marker` heading.
    """
    head, found, _ = report.read_text().partition(marker)
    if not found:
        raise ValueError(f"{report} has no '{marker}' heading to put the table under")
    report.write_text(f"{head}{marker}\n\n{body}")


def gains_plot(cells: list[dict], path: Path) -> None:
    """Tuning success against the arm gain and against the object gain, one labelled point per
    probed cell (`research.sensitivity`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    probed = [c for c in cells if c["arm_gain"] is not None]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, key, ideal, label in ((axes[0], "arm_gain", 0, "arm gain (0: aims past its own arm)"),
                                  (axes[1], "object_gain", 1, "object gain (1: aims at the object)")):
        for c in probed:
            ax.scatter(c[key], 100 * c["k"] / c["n"], color="C1" if "corrnoise" in c["cell"] else "C0")
            ax.annotate(c["cell"], (c[key], 100 * c["k"] / c["n"]), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
        ax.axvline(ideal, color="grey", linestyle=":")
        ax.set(xlabel=label, xlim=(-1, 1.3))
        ax.grid(alpha=0.3)
    axes[0].set(ylabel="tuning success (%)", ylim=(0, 100))
    fig.suptitle("Recipe cells: success against where the waist command looks (median of 20 episodes; "
                 "orange: AR(1) recovery demonstrations)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_report(root: Path, report: Path) -> list[dict]:
    """Put the table of the finished cells under `root` into `report` after its MARKER heading
    (replacing what was there), every cell's record into `root/cells.json` and, where cells were
    probed, the plot `root_gains.png`."""
    cells = [read_cell(p) for p in finished_cells(root, "tuning.json")]
    command = f"python -m research.recipe_report --root {root} --report {report}"
    figure = root.with_name(root.name + "_gains.png")
    plotted = any(c["arm_gain"] is not None for c in cells)
    note = f"; plot `{figure.name}`" if plotted else ""
    put_under_marker(report, f"Written by `{command}`{note}.\n\n{_floor_line(root)}{cells_markdown(cells)}")
    (root / "cells.json").write_text(json.dumps(cells, indent=1) + "\n")
    if plotted:
        gains_plot(cells, figure)
    return cells


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--root", type=Path, default=Path("results/recipe"))
    p.add_argument("--report", type=Path, default=Path("results/recipe.md"))
    args = p.parse_args(argv)
    write_report(args.root, args.report)
    print(args.report.read_text())


if __name__ == "__main__":
    main()
