"""Summarise a hyperparameter sweep: one row per run folder, scored on the tuning seeds."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from benchmarks.protocol.stats import wilson
from kitchen_sim.dataset import atomic_write_text


def sweep_rows(root: Path) -> list[dict]:
    """One row per finished run `root/<name>/` (one with a summary.json), sorted by name.

    A row holds the run's training command, epochs, minutes, best val loss and selection, and
    `tuning`: the overall score of its tuning.json (`mgu eval --seed-range tuning`), or None.

    Raises:
        ValueError: a run's tuning.json was made on seeds other than the tuning seeds.
    """
    rows = []
    for run in sorted(p for p in Path(root).iterdir() if (p / "summary.json").is_file()):
        summary = json.loads((run / "summary.json").read_text())
        record = run / "train_command.json"
        command = json.loads(record.read_text())["command"] if record.is_file() else "(not recorded)"
        tuning = _tuning_score(run / "tuning.json")
        rows.append({"name": run.name, "command": command, "epochs": summary["epochs"],
                     "train_minutes": summary["train_seconds"] / 60,
                     "best_val_loss": summary["best_val_loss"], "best_val_epoch": summary["best_val_epoch"],
                     "selected_by": summary.get("selected_by"),
                     "selected_epoch": summary.get("best_success_epoch"), "tuning": tuning})
    return rows


def _tuning_score(path: Path) -> dict | None:
    """The overall score in `mgu eval`'s JSON at `path`, or None when there is none.

    Raises:
        ValueError: its `_config.json` says it was made on seeds other than the tuning seeds.
    """
    if not path.is_file():
        return None
    config = path.with_name(path.stem + "_config.json")
    args = json.loads(config.read_text())["args"] if config.is_file() else {}
    if config.is_file() and args.get("seed_range", args.get("seeds")) != "tuning":  # `seeds`: its first name
        raise ValueError(f"{path} was not made on the tuning seeds (see {config.name}); "
                         "rerun it with `mgu eval --seed-range tuning`")
    return json.loads(path.read_text())["summary"]["overall"]


def write_report(rows: list[dict], out: Path, title: str, command: str = "") -> None:
    """Write the rows as `out` with the suffix .md (a table and the commands) and .json.

    Args:
        rows: from `sweep_rows`.
        title: the heading of the .md.
        command: the command that made the report, named in the .md when given.
    """
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out.with_suffix(".json"), json.dumps(rows, indent=1))
    lines = [f"# {title}\n", "Each run trained with `mgu train` (command below); its best checkpoint "
             "(`selected by`) scored by `mgu eval --seed-range tuning` on the tuning seeds "
             "(2,000,000 + 10,000 k + 1,000 + i for task k): never the evaluation seeds of the tables.\n",
             *([f"Report written by `{command}`.\n"] if command else []),
             "| run | epochs | train min | best val loss (epoch) | selected by (epoch) | tuning success | Wilson 95 % |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        t = r["tuning"]
        score = f"{t['k']}/{t['n']} ({100 * t['rate']:.0f} %)" if t else "not scored"
        interval = "[{:.0f}, {:.0f}]".format(*(100 * x for x in wilson(t["k"], t["n"]))) if t else "–"
        if r["selected_by"] == "success_rate":
            selected = f"closed loop ({r['selected_epoch']})"
        else:
            selected = f"val loss ({r['best_val_epoch']})"
        lines.append(f"| {r['name']} | {r['epochs']} | {r['train_minutes']:.1f} | {r['best_val_loss']:.4f} "
                     f"({r['best_val_epoch']}) | {selected} | {score} | {interval} |")
    lines += ["", "Commands:", ""] + [f"- {r['name']}: `{r['command']}`" for r in rows]
    atomic_write_text(out.with_suffix(".md"), "\n".join(lines) + "\n")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("root", type=Path, help="folder of run folders")
    p.add_argument("--out", type=Path, required=True, help="output prefix (writes .md and .json)")
    p.add_argument("--title", default="Hyperparameter sweep")
    args = p.parse_args()
    command = "python -m research.tuning " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    write_report(sweep_rows(args.root), args.out, args.title, command)
    print(args.out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()
