"""The data-scaling study's table and plot: success on the evaluation seeds against demonstrations
per task, one line per (row, data kind), from the finished cells of `results/data_scaling/`."""

from __future__ import annotations

import argparse
import json
import re
import statistics
from pathlib import Path

from benchmarks.protocol.failures import STAGE_LABELS, failure_counts
from benchmarks.protocol.stats import wilson
from research.recipe_report import finished_cells, put_under_marker, read_gains

CELL_NAME = re.compile(r"^(?P<row>[a-z_]+)-(?P<kind>clean|noisy)-(?P<n>\d+)-s(?P<seed>\d+)$")


def read_cell(folder: Path) -> dict:
    """One finished cell (a folder written by scripts/data_scaling.sh) as a flat record.

    Raises:
        ValueError: the folder's name is not ROW-KIND-N-sSEED.
        FileNotFoundError: a file the script copies is missing (an unfinished cell).
    """
    match = CELL_NAME.match(folder.name)
    if match is None:
        raise ValueError(f"{folder} is not a data-scaling cell: its name must be ROW-KIND-N-sSEED, "
                         "e.g. proposed-noisy-144-s0")
    scores = json.loads((folder / "eval.json").read_text())
    summary = json.loads((folder / "summary.json").read_text())
    command = json.loads((folder / "train_command.json").read_text())["command"]
    overall = scores["summary"]["overall"]
    gains = read_gains(folder)  # `research.sensitivity`, where the cell was probed
    return {
        "cell": folder.name, "row": match["row"], "kind": match["kind"], "per_task": int(match["n"]),
        "seed": int(match["seed"]), "k": overall["k"], "n": overall["n"],
        "tasks": {t: (s["k"], s["n"]) for t, s in scores["summary"]["tasks"].items()},
        "failures": failure_counts(scores["rollouts"]), "command": command,
        "train_minutes": summary["train_seconds"] / 60,
        "object_gain": gains.get("object_gain"), "arm_gain": gains.get("arm_gain"),
        "val_mid_over_final": mid_training_ratio(folder),
    }


def mid_training_ratio(folder: Path) -> float | None:
    """The plan's under-training check: the validation action loss (ACT: its L1) at the epoch where
    the learning rate has fallen to half its peak, divided by its final value; above 1.10 the cell
    was still learning at the fixed budget. None without per-epoch metrics or a validation loss."""
    path = folder / "metrics.jsonl"
    if not path.exists():
        return None
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    key = next((k for k in ("val_action", "val_l1") if rows and k in rows[-1]), None)
    if key is None or not all("lr" in r for r in rows):
        return None
    peak = max(range(len(rows)), key=lambda i: rows[i]["lr"])
    half = rows[peak]["lr"] / 2
    mid = min(rows[peak:], key=lambda r: abs(r["lr"] - half))
    return mid[key] / rows[-1][key]


def points(cells: list[dict]) -> list[dict]:
    """One point per (row, kind, demos per task): seeds pooled (Wilson interval of the pooled
    rollouts) and their spread (mean and sd of the per-seed success rates)."""
    groups: dict[tuple[str, str, int], list[dict]] = {}
    for c in cells:
        groups.setdefault((c["row"], c["kind"], c["per_task"]), []).append(c)
    out = []
    for (row, kind, per_task), group in sorted(groups.items()):
        k, n = sum(c["k"] for c in group), sum(c["n"] for c in group)
        rates = [c["k"] / c["n"] for c in group]
        lo, hi = wilson(k, n)
        out.append({"row": row, "kind": kind, "per_task": per_task, "seeds": sorted(c["seed"] for c in group),
                    "k": k, "n": n, "rate": k / n, "low": lo, "high": hi,
                    "seed_mean": statistics.mean(rates),
                    "seed_sd": statistics.stdev(rates) if len(rates) > 1 else None})
    return out


def markdown(cells: list[dict], pts: list[dict]) -> str:
    """The points, the cells with their failure stages, and the commands, as Markdown."""
    lines = ["| row | demos | per task | seeds | success (pooled) | Wilson 95 % | mean ± sd over seeds |",
             "|---" * 7 + "|"]
    for p in pts:
        spread = "–" if p["seed_sd"] is None else f"{100 * p['seed_mean']:.0f} ± {100 * p['seed_sd']:.0f} %"
        lines.append(f"| {p['row']} | {p['kind']} | {p['per_task']} | {len(p['seeds'])} | {p['k']}/{p['n']} "
                     f"({100 * p['rate']:.0f} %) | [{100 * p['low']:.0f}, {100 * p['high']:.0f}] | {spread} |")
    tasks = list(cells[0]["tasks"]) if cells else []
    header = ["cell", *tasks, *STAGE_LABELS, "object gain", "arm gain", "val mid / final", "train min"]
    lines += ["", "Per cell: successes per task and failures by the stage they stopped at:", "",
              "| " + " | ".join(header) + " |", "|---" * len(header) + "|"]
    for c in cells:
        per_task = " | ".join(f"{k}/{n}" for k, n in (c["tasks"].get(t, (0, 0)) for t in tasks))
        stages = " | ".join(str(c["failures"][s]) for s in STAGE_LABELS)
        gains = " | ".join("–" if c[g] is None else f"{c[g]:.2f}" for g in ("object_gain", "arm_gain"))
        ratio = "–" if c["val_mid_over_final"] is None else f"{c['val_mid_over_final']:.2f}"
        lines.append(f"| `{c['cell']}` | {per_task} | {stages} | {gains} | {ratio} | {c['train_minutes']:.0f} |")
    lines += ["", "*val mid / final*: the validation action loss (ACT: L1) where the learning rate has fallen "
              "to half its peak, over its final value; above 1.10 the plan reads the cell as still learning "
              "at its step budget (under-trained), not saturated.",
              "", "Commands (each then `mgu eval --run RUN --rollouts 20 --workers 2 --out RUN/eval.json`):",
              ""]
    lines += [f"- `{c['cell']}`: `{c['command']}`" for c in cells]
    return "\n".join(lines) + "\n"


OVERLAY_MARKERS = ("s", "^", "D", "v")  # one hollow marker per overlay, in order


def plot(pts: list[dict], path: Path, overlays: list[tuple[list[dict], str]] = ()) -> None:
    """Success against demonstrations per task (log scale), one line per (row, kind), with the
    pooled Wilson intervals; the points of each overlay (another budget's, say) in the same colour
    per line, hollow and dotted, their legend entries suffixed with the overlay's label."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    everything = [*pts, *(p for o, _ in overlays for p in o)]
    lines = sorted({(p["row"], p["kind"]) for p in everything})
    colours = {line: f"C{i}" for i, line in enumerate(lines)}
    for k, (source, label) in enumerate([(pts, ""), *overlays]):
        hollow = k > 0
        for row, kind in lines:
            mine = [p for p in source if (p["row"], p["kind"]) == (row, kind)]
            if not mine:
                continue
            x = [p["per_task"] * (1 + 0.04 * k) for p in mine]  # nudged so the bars stay apart
            y = [100 * p["rate"] for p in mine]
            err = [[100 * (p["rate"] - p["low"]) for p in mine], [100 * (p["high"] - p["rate"]) for p in mine]]
            style = ":" if hollow else "-" if kind == "noisy" else "--"
            marker = OVERLAY_MARKERS[(k - 1) % len(OVERLAY_MARKERS)] if hollow else "o"
            ax.errorbar(x, y, yerr=err, marker=marker, capsize=3, linestyle=style,
                        color=colours[(row, kind)], markerfacecolor="white" if hollow else colours[(row, kind)],
                        label=f"{row}, {kind} demos" + (f", {label}" if hollow else ""))
    ax.set_xscale("log", base=2)
    ticks = sorted({p["per_task"] for p in everything})
    ax.set_xticks(ticks, [str(t) for t in ticks])
    ax.set(xlabel="demonstrations per task (4 of them validation)", ylabel="success on evaluation seeds (%)",
           ylim=(0, 100), title="Success against data (Wilson 95 % intervals, seeds pooled)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the axes, over no point
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def write_report(root: Path, report: Path, overlays: list[tuple[Path, str]] = ()) -> list[dict]:
    """Put the table of the finished cells under `root` into `report` after its "## Cells" heading
    (replacing what was there); write `root/points.json` and the plot `root.png`, on which the
    finished cells of each (folder, label) of `overlays` are drawn too, under that label."""
    cells = [read_cell(p) for p in finished_cells(root, "eval.json")]
    pts = points(cells)
    extra = [(points([read_cell(p) for p in finished_cells(folder, "eval.json")]), label)
             for folder, label in overlays]
    command = f"python -m research.scaling_report --root {root} --report {report}"
    command += "".join(f" --overlay {folder} --overlay-label '{label}'" for folder, label in overlays)
    put_under_marker(report, f"Written by `{command}`; plot `{root.name}.png`.\n\n{markdown(cells, pts)}")
    (root / "points.json").write_text(json.dumps(pts, indent=1) + "\n")
    if pts:
        plot(pts, root.parent / f"{root.name}.png", extra)
    return pts


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--root", type=Path, default=Path("results/data_scaling"))
    p.add_argument("--report", type=Path, default=Path("results/data_scaling.md"))
    p.add_argument("--overlay", type=Path, action="append", default=[],
                   help="also draw the finished cells of this folder on the plot (hollow markers), "
                        "e.g. results/data_scaling_4x; its cells stay out of the table. Repeat for more")
    p.add_argument("--overlay-label", action="append", default=[],
                   help="legend suffix of the overlay's lines, one per --overlay in the same order "
                        "(default: the folder's name)")
    args = p.parse_args(argv)
    if len(args.overlay_label) > len(args.overlay):
        p.error(f"{len(args.overlay_label)} --overlay-label for {len(args.overlay)} --overlay: give one per overlay")
    labels = [*args.overlay_label, *(folder.name for folder in args.overlay[len(args.overlay_label):])]
    write_report(args.root, args.report, list(zip(args.overlay, labels, strict=True)))
    print(args.report.read_text())


if __name__ == "__main__":
    main()
