"""`results/protocol2.json` for programs to read: protocol 2's blind floor, expert and learned rows.

    python -m research.protocol2_report --results results/protocol2 --out results/protocol2.json

Reads `mgu eval` result files from RESULTS: `expert.json`, `blind.json` and every `row_<name>.json`
(a learned row; its dataset's size per task is read through the run's `train_command.json`); and
every `mgu table` result `table<name>.json` there, whose learned rows become `<table>/<row>` (their
dataset's size per task read from the committed cells `table<name>_cells/<row>_seed*/cell.json`,
so that a machine without the datasets writes the same file; else through the table's `--data`).
Rates are fractions of the evaluation seeds' rollouts; a file of another protocol or seed range is
refused.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from kitchen_sim.dataset import atomic_write_text


def _rates(result: dict) -> dict:
    summary = result["summary"]
    return {"overall": summary["overall"]["rate"], "rollouts": summary["overall"]["n"],
            "per_task": {task: s["rate"] for task, s in summary["tasks"].items()}}


def _read(path: Path) -> dict:
    result = json.loads(path.read_text())
    if result.get("protocol_version") != "2.0":
        raise ValueError(f"{path} was scored under protocol {result.get('protocol_version')}, not 2.0")
    if "tuning" in result.get("command", ""):
        raise ValueError(f"{path} was scored on the tuning seeds; the report reads evaluation seeds only")
    return result


def _demos_per_task(run: Path) -> int | None:
    """The episodes per task of the dataset `run` was trained on (its `train_command.json`), or None."""
    try:
        data = Path(json.loads((run / "train_command.json").read_text())["args"]["data"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return _episodes_per_task(data)


def _episodes_per_task(data: Path) -> int | None:
    try:
        episodes = json.loads((data / "manifest.json").read_text())["episodes"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    counts = {}
    for e in episodes:
        counts[e["task"]] = counts.get(e["task"], 0) + 1
    return max(counts.values()) if counts else None


def _cells_demos_per_task(cells: Path, row: str) -> int | None:
    """The episodes per task (training + validation) recorded in a table row's committed cells, or None."""
    for cell in sorted(cells.glob(f"{row}_seed*/cell.json")):
        try:
            per_task = json.loads(cell.read_text())["key"]["dataset"]["episodes_per_task"]
            return max(split["train"] + split["val"] for split in per_task.values())
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            continue
    return None


def report(results: Path) -> dict:
    """The `results/protocol2.json` body from the result files in `results`."""
    out = {"blind_floor": _rates(_read(results / "blind.json")), "expert": _rates(_read(results / "expert.json")),
           "rows": {}, "commands": {}}
    out["commands"] = {name: _read(results / f"{name}.json")["command"] for name in ("blind", "expert")}
    for path in sorted(results.glob("row_*.json")):
        result = _read(path)
        name = path.stem.removeprefix("row_")
        row = {"overall": result["summary"]["overall"]["rate"], "demos_per_task": None}
        row["demos_per_task"] = _demos_per_task(Path(result["agent"].partition(":")[2]))
        out["rows"][name] = row
        out["commands"][name] = result["command"]
    for path in sorted(results.glob("table*.json")):
        if path.stem.endswith("_config"):
            continue
        table = _read(path)
        words = shlex.split(table["command"])
        data = Path(words[words.index("--data") + 1]) if "--data" in words else None
        for name, row in table["rows"].items():
            if name in ("blind", "expert"):
                continue
            demos = _cells_demos_per_task(results / f"{path.stem}_cells", name)
            if demos is None and data:
                demos = _episodes_per_task(data)
            out["rows"][f"{path.stem}/{name}"] = {"overall": row["overall"]["rate"], "rollouts": row["overall"]["n"],
                                                  "train_seeds": row["train_seeds"], "demos_per_task": demos}
            out["commands"][f"{path.stem}/{name}"] = table["command"]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m research.protocol2_report", description=__doc__.split("\n")[0])
    parser.add_argument("--results", type=Path, default=Path("results/protocol2"))
    parser.add_argument("--out", type=Path, default=Path("results/protocol2.json"))
    args = parser.parse_args(argv)
    try:
        body = report(args.results)
    except (OSError, ValueError, KeyError) as err:
        parser.error(str(err))
    atomic_write_text(args.out, json.dumps(body, indent=1) + "\n")
    print(json.dumps({k: body[k]["overall"] for k in ("blind_floor", "expert")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
