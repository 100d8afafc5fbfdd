"""Summarise a hyperparameter sweep: one row per run folder, scored on the tuning seeds."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from benchmarks.stats import wilson


def sweep_rows(root: Path) -> list[dict]:
    """Every `root/<name>/` holding summary.json (training) and tuning.json (`mgu eval --seeds tuning`)."""
    rows = []
    for run in sorted(p for p in Path(root).iterdir() if (p / "summary.json").is_file()):
        summary = json.loads((run / "summary.json").read_text())
        command = json.loads((run / "train_command.json").read_text())["command"]
        scored = run / "tuning.json"
        tuning = json.loads(scored.read_text())["summary"]["overall"] if scored.is_file() else None
        rows.append({"name": run.name, "command": command, "epochs": summary["epochs"],
                     "train_minutes": summary["train_seconds"] / 60,
                     "best_val_loss": summary["best_val_loss"], "best_val_epoch": summary["best_val_epoch"],
                     "selected_epoch": summary.get("best_success_epoch"), "tuning": tuning})
    return rows


def write_report(rows: list[dict], out: Path, title: str, command: str = "") -> None:
    """`out`.md and `out`.json; `command` is the one that made the report."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(rows, indent=1))
    lines = [f"# {title}\n", "Each run trained with `mgu train` (command below), its best checkpoint "
             "(closed-loop selection on seeds 2,000,000+) scored by `mgu eval --seeds tuning` on "
             "seeds 2,001,000+: never the evaluation seeds of the tables.\n",
             *([f"Report written by `{command}`.\n"] if command else []),
             "| run | epochs | train min | best val loss (epoch) | selected epoch | tuning success | Wilson 95 % |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        t = r["tuning"]
        score = f"{t['k']}/{t['n']} ({100 * t['rate']:.0f} %)" if t else "not scored"
        lo, hi = wilson(t["k"], t["n"]) if t else (0.0, 0.0)
        lines.append(f"| {r['name']} | {r['epochs']} | {r['train_minutes']:.1f} | {r['best_val_loss']:.4f} "
                     f"({r['best_val_epoch']}) | {r['selected_epoch']} | {score} | "
                     f"[{100 * lo:.0f}, {100 * hi:.0f}] |")
    lines += ["", "Commands:", ""] + [f"- {r['name']}: `{r['command']}`" for r in rows]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("root", type=Path, help="folder of run folders")
    p.add_argument("--out", type=Path, required=True, help="output prefix (writes .md and .json)")
    p.add_argument("--title", default="Hyperparameter sweep")
    args = p.parse_args()
    command = "python -m benchmarks.tuning " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    write_report(sweep_rows(args.root), args.out, args.title, command)
    print(args.out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()
