"""The paper's Table I beside this project's three-seed tables: each row's success and its paired
reading against `proposed`, one column per table, from the study reports' JSON alone.

    python -m research.paper_comparison \
        --tables "paper recipe=results/study_results.json" \
                 "aiming recipe=results/table1_aim/ema/study_results.json" \
        --out results/paper_comparison

Each TABLE is NAME=FILE, FILE a `research.study_report` record (its `rows` and `comparisons`). Writes
OUT.md and OUT.json. A row a table lacks is a dash; the readings (reproduced, reversed, not
reproduced, not settled) are the study report's, by the rule of `results/study.md`.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from collections import Counter
from pathlib import Path

from benchmarks.study.paper import PAPER_TABLE1, ROW_LABELS
from kitchen_sim.dataset import atomic_write_text
from research.study_report import MATCH, REFERENCE


def parse_table(spec: str) -> tuple[str, Path]:
    """``NAME=FILE`` -> (NAME, FILE); a clear error for anything else."""
    name, sep, file = spec.partition("=")
    if not sep or not name.strip() or not file.strip():
        raise argparse.ArgumentTypeError(f"{spec!r} is not NAME=FILE; e.g. 'paper recipe=results/study_results.json'")
    return name.strip(), Path(file.strip())


def read_study(path: Path) -> dict:
    """A `research.study_report` record, checked for the parts this report reads."""
    try:
        record = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"{path} does not exist; write it with `python -m research.study_report --out "
                         f"{path.with_suffix('')}`") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path} is not JSON ({e}); write it again with `python -m research.study_report`") from None
    if not isinstance(record, dict) or "rows" not in record or "comparisons" not in record:
        raise ValueError(f"{path} is not a study report (no 'rows' and 'comparisons'); "
                         "write it with `python -m research.study_report`")
    return record


def column(record: dict, source: Path) -> dict:
    """One table's column: per Table I row its pooled success and the paired reading against proposed."""
    rows = {}
    for variant in PAPER_TABLE1:
        row = record["rows"].get(variant)
        if row is None:
            continue
        overall = row["overall"]
        entry = {"k": overall["k"], "n": overall["n"], "rate": overall["rate"],
                 "wilson95": overall["wilson95"], "seeds": len(row["seeds"])}
        comparison = record["comparisons"].get(variant)
        if comparison is not None:
            entry |= {"difference": comparison["difference"], "interval": [comparison["low"], comparison["high"]],
                      "p_value": comparison["p_value"], "reading": comparison["paper_reading"]}
        rows[variant] = entry
    readings = Counter(_short(r["reading"]) for r in rows.values() if "reading" in r)
    return {"source": str(source), "rows": rows, "readings": dict(sorted(readings.items()))}


def compare(tables: list[tuple[str, Path]]) -> dict:
    """The paper's Table I and one column per (name, study report file)."""
    if len({name for name, _ in tables}) != len(tables):
        raise ValueError("two tables share a name; give each NAME=FILE its own NAME")
    paper = {v: {"k": sum(row), "n": 10 * len(row)} for v, row in PAPER_TABLE1.items()}
    return {"reference": REFERENCE, "paper": paper,
            "tables": {name: column(read_study(path), path) for name, path in tables}}


def _short(reading: str) -> str:
    """'not reproduced: equal within ±10' -> 'not reproduced' (the count's key)."""
    return reading.split(":")[0]


def _cell(entry: dict | None) -> str:
    if entry is None:
        return "–"
    seeds = f"{entry['seeds']} seed" + ("s" if entry["seeds"] != 1 else "")
    text = f"{100 * entry['rate']:.0f} % ({entry['k']}/{entry['n']}, {seeds})"
    if "difference" in entry:
        low, high = entry["interval"]
        text += (f"; {100 * entry['difference']:+.1f} [{100 * low:+.1f}, {100 * high:+.1f}], "
                 f"{_short(entry['reading'])}")
    return text


def markdown(record: dict, command: str) -> str:
    tables = record["tables"]
    lines = ["# The paper's Table I beside this project's", "", f"Command: `{command}`", "",
             "Each cell: the row's pooled success on the evaluation seeds; then its paired difference from "
             "`proposed` (points, 95 % interval) and how that reads the paper's ordering: *reproduced* (the "
             "difference holds with the paper's sign), *reversed*, *not reproduced* (equal within "
             f"±{100 * MATCH:.0f} points) "
             "or *not settled* (`research.study_report`, the rule of `results/study.md`). The paper's column "
             "is the real robot, 10 trials per task.", "",
             "| Row | paper (real robot) | " + " | ".join(tables) + " |",
             "|---|---|" + "---|" * len(tables)]
    for variant, paper in record["paper"].items():
        cells = [_cell(t["rows"].get(variant)) for t in tables.values()]
        lines.append(f"| {ROW_LABELS.get(variant, variant)} | {paper['k']}/{paper['n']} "
                     f"({100 * paper['k'] / paper['n']:.0f} %) | " + " | ".join(cells) + " |")
    lines += ["", "Readings of the paper's orderings against `proposed`, per table:", ""]
    for name, t in tables.items():
        counts = ", ".join(f"{k} {n}" for k, n in t["readings"].items()) or "none yet"
        lines.append(f"- {name} (`{t['source']}`): {counts}.")
    return "\n".join(lines) + "\n"


def write_report(tables: list[tuple[str, Path]], out: Path, command: str) -> dict:
    """Write OUT.md and OUT.json; returns the record."""
    record = compare(tables)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out.with_suffix(".json"), json.dumps(dict(record, command=command), indent=1) + "\n")
    atomic_write_text(out.with_suffix(".md"), markdown(record, command))
    return record


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tables", type=parse_table, nargs="+", required=True, metavar="NAME=FILE",
                   help="a study report's JSON (`research.study_report`) and the column's name")
    p.add_argument("--out", type=Path, default=Path("results/paper_comparison"))
    args = p.parse_args(argv)
    command = shlex.join(["python", "-m", "research.paper_comparison", *(sys.argv[1:] if argv is None else argv)])
    try:
        write_report(args.tables, args.out, command)
    except ValueError as e:
        p.error(str(e))
    print(args.out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()
