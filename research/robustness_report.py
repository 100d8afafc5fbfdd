"""The visual-robustness study's reading: each row trained on nominal and on randomised data, both
scored by `mgu robustness`, judged by the rule written in results/robustness.md before the runs.

    python -m research.robustness_report --results results/robustness --report results/robustness.md
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from benchmarks.study.robustness import plot_robustness
from research.recipe_report import put_under_marker

MARKER = "## Results"
# The rule's conditions (results/robustness.md): a few degrees of camera error, +-30 % light and
# changed colours; the randomised model must stay within WITHIN points of its own nominal success
# under each, and its nominal success no more than WITHIN points below the nominal model's.
RULE_CONDITIONS = ("camera_rot_2deg", "camera_shift_2cm", "light_30pct", "colours_20pct")
WITHIN = 10  # points
NOISE = 14  # points: about half the width of a 50-rollout Wilson interval, the plan's "about +-14"
DATA_KINDS = ("nominal", "randomised")


def read_scores(results: Path) -> dict[str, dict]:
    """`{kind: record}` of the `mgu robustness` records `results/nominal.json` and
    `results/randomised.json`.

    Raises:
        FileNotFoundError: one of them is missing (the study's `score` step has not run).
    """
    out = {}
    for kind in DATA_KINDS:
        path = results / f"{kind}.json"
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing: run `scripts/robustness_study.sh score` first")
        out[kind] = json.loads(path.read_text())
    return out


def _points(summary: dict) -> float:
    return 100 * summary["k"] / summary["n"]


def verdict(nominal_rows: dict, randomised_rows: dict, row: str) -> dict:
    """The rule applied to `row`: each rule condition's drop (points) of the randomised model below
    its own nominal success, the nominal cost of randomising, and whether randomisation works.

    A single condition short by more than WITHIN but at most NOISE points is reported as inside the
    interval, not counted against the row (as the plan says); a second one, or one beyond NOISE, is.
    """
    mine = randomised_rows[row]
    own, theirs = _points(mine["none"]), _points(nominal_rows[row]["none"])
    drops = {c: own - _points(mine[c]) for c in RULE_CONDITIONS}
    short = [c for c, d in drops.items() if d > WITHIN]
    inside = len(short) == 1 and drops[short[0]] <= NOISE
    return {"row": row, "nominal_of_nominal": theirs, "nominal_of_randomised": own,
            "nominal_cost": theirs - own, "drops": drops, "short": short, "short_inside_interval": inside,
            "works": (not short or inside) and theirs - own <= WITHIN}


def scored_on_both(scores: dict[str, dict]) -> list[str]:
    """The rows with a model of each data kind, in the nominal record's order."""
    return [r for r in scores["nominal"]["rows"] if r in scores["randomised"]["rows"]]


def markdown(scores: dict[str, dict]) -> str:
    """Per row scored on both data kinds: success per condition of the nominal-data and the
    randomised-data model, the change (points) from each one's nominal, and the rule's verdict."""
    nominal, randomised = (scores[k]["rows"] for k in DATA_KINDS)
    rows = scored_on_both(scores)
    conditions = scores["nominal"]["conditions"]
    lines = []
    for row in rows:
        lines += [f"### {row}", "", "| condition | trained on nominal data | vs its nominal "
                  "| trained on randomised data | vs its nominal |", "|---|---|---|---|---|"]
        for c in conditions:
            cells = []
            for table in (nominal, randomised):
                s = table[row][c]
                lo, hi = (100 * x for x in s["wilson95"])
                change = _points(s) - _points(table[row]["none"])
                cells += [f"{s['k']}/{s['n']} [{lo:.0f}, {hi:.0f}]", "–" if c == "none" else f"{change:+.0f}"]
            mark = " (rule)" if c in RULE_CONDITIONS else ""
            lines.append(f"| {c}{mark} | " + " | ".join(cells) + " |")
        v = verdict(nominal, randomised, row)
        drops = ", ".join(f"{c} {v['drops'][c]:.0f}" for c in RULE_CONDITIONS)
        reading = "**works**" if v["works"] else "**does not work**"
        if v["short_inside_interval"]:
            reading += f" ({v['short'][0]} short by {v['drops'][v['short'][0]]:.0f} points, inside the interval)"
        lines += ["", f"Rule: drops of the randomised model below its own nominal {v['nominal_of_randomised']:.0f} % "
                      f"({drops} points, a negative drop a rise; at most {WITHIN} each), nominal cost of randomising "
                      f"{v['nominal_cost']:+.0f} points (at most {WITHIN}; negative: the randomised model scored "
                      f"higher): randomisation {reading} for {row}.", ""]
    missing = sorted({r for k in DATA_KINDS for r in scores[k].get("missing", {})})
    if missing:
        lines.append(f"Not scored yet (no trained model): {', '.join(missing)}.\n")
    lines += ["Commands:", ""] + [f"- {k} data: `{scores[k]['command']}`" for k in DATA_KINDS]
    return "\n".join(lines) + "\n"


def write_report(results: Path, report: Path) -> dict:
    """Put the reading of `results/{nominal,randomised}.json` under the report's "## Results"
    heading (the plan above it stays) and draw `results/compare.png`: success against perturbation
    size, one colour per row, dashed and hollow for its nominal-data model. Returns the verdicts by row."""
    scores = read_scores(results)
    command = f"python -m research.robustness_report --results {results} --report {report}"
    put_under_marker(report, f"Written by `{command}`; plot `{results.name}/compare.png`.\n\n{markdown(scores)}",
                     MARKER)
    nominal, randomised = (scores[k]["rows"] for k in DATA_KINDS)
    rows = scored_on_both(scores)
    both = {f"{row}, {kind} data": scores[kind]["rows"][row] for row in rows for kind in DATA_KINDS}
    styles = {f"{row}, {kind} data": {"color": f"C{i}", "linestyle": "--" if kind == "nominal" else "-",
                                      "markerfacecolor": "white" if kind == "nominal" else f"C{i}"}
              for i, row in enumerate(rows) for kind in DATA_KINDS}
    plot_robustness(both, scores["nominal"]["sizes"], results / "compare.png", styles)
    return {row: verdict(nominal, randomised, row) for row in rows}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", type=Path, default=Path("results/robustness"),
                   help="the folder with nominal.json and randomised.json (`scripts/robustness_study.sh score`)")
    p.add_argument("--report", type=Path, default=Path("results/robustness.md"))
    args = p.parse_args(argv)
    write_report(args.results, args.report)
    print(args.report.read_text().partition(MARKER)[2])


if __name__ == "__main__":
    main()
