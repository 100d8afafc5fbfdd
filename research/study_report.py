"""The three-seed study's report, from the committed cells of `mgu table` alone: each row's
success per training seed, paired comparisons against `proposed`, failure stages, KL activity.

    python -m research.study_report --cells results/table1_cells --out results/study_results

writes OUT.md, OUT.json and OUT_failures.png (the failures of each row, stacked by stage). The
verdicts follow the rule written in results/study.md before the runs. `--cells` takes several
folders where rows live in separate tables (`proposed_literal`'s against `proposed`):

    python -m research.study_report --cells results/table1_cells results/table1_literal_cells \
        --variants proposed proposed_literal --out results/study_literal
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from benchmarks.figures.study import plot_failure_stages
from benchmarks.protocol.failures import STAGE_LABELS, failure_counts
from benchmarks.protocol.paired import outcomes_of, paired_bootstrap
from benchmarks.protocol.stats import summarise
from benchmarks.study.cells import CELL_FILE, ROLLOUTS_FILE, row_seeds
from benchmarks.study.paper import PAPER_TABLE1, ROW_LABELS, TASK_ORDER
from benchmarks.study.table import row_summary
from mgu_policy.rows import TABLE_ROWS
from research.recipe_report import kl_activity

REFERENCE = "proposed"
ALPHA = 0.05  # a difference holds at p < ALPHA / comparisons (Bonferroni); "nominal only" below ALPHA
MATCH = 0.10  # a row matches the reference when the interval includes 0 and lies within +-MATCH


def read_cells(cells: Path | Sequence[Path], variants: list[str]) -> dict[str, dict[int, dict]]:
    """variant -> training seed -> {"rollouts", "metrics", "cell"} for every committed cell in
    `cells`, one cells folder or several ("cell": its cell.json).

    Raises:
        ValueError: two of the folders hold the same (variant, seed) cell.
    """
    found: dict[str, dict[int, dict]] = {}
    where: dict[tuple[str, int], Path] = {}
    for variant in variants:
        for root in _roots(cells):
            for seed, folder in row_seeds(root, variant).items():
                if not (folder / ROLLOUTS_FILE).is_file():
                    continue
                if (variant, seed) in where:
                    raise ValueError(f"{variant} seed {seed} is committed twice, in {where[variant, seed]} and "
                                     f"{folder}; pass only one of those cells folders")
                where[variant, seed] = folder
                found.setdefault(variant, {})[seed] = _cell(folder)
    return {v: dict(sorted(seeds.items())) for v, seeds in found.items()}


def _cell(folder: Path) -> dict:
    """One committed cell's evaluation rollouts, cell.json and training curves."""
    metrics, record = folder / "metrics.jsonl", folder / CELL_FILE
    return {"rollouts": json.loads((folder / ROLLOUTS_FILE).read_text()),
            "cell": json.loads(record.read_text()) if record.is_file() else {},
            "metrics": [json.loads(x) for x in metrics.read_text().splitlines() if x.strip()]
            if metrics.is_file() else []}


def verdict(comparison: dict, comparisons: int) -> str:
    """The rule of results/study.md for one paired comparison (row minus reference)."""
    if comparison["p_value"] < ALPHA / comparisons:
        return "holds: " + ("better" if comparison["difference"] > 0 else "worse")
    if comparison["p_value"] < ALPHA:
        return "nominal only: " + ("better" if comparison["difference"] > 0 else "worse")
    if -MATCH <= comparison["low"] and comparison["high"] <= MATCH:
        return "matches"
    return "not settled"


def paper_reading(variant: str, comparison: dict) -> str:
    """How this study reads the paper's ordering of `variant` against proposed (Table I, where
    proposed is above every other row): reproduced (the difference holds with the paper's sign),
    reversed (it holds with the other sign), not reproduced (the rows match within +-MATCH),
    or not settled."""
    paper = sum(PAPER_TABLE1[variant]) - sum(PAPER_TABLE1[REFERENCE])
    if comparison["verdict"] == "matches":
        return f"not reproduced: equal within ±{100 * MATCH:.0f}"
    if not comparison["verdict"].startswith("holds"):
        return "not settled"
    return "reproduced" if (comparison["difference"] > 0) == (paper > 0) else "reversed"


def study(cells: Path | Sequence[Path], variants: list[str], draws: int = 10_000, found: dict | None = None) -> dict:
    """Everything the report shows, as JSON values (from `found`, `read_cells`' answer, when given)."""
    found = read_cells(cells, variants) if found is None else found
    if not found:
        raise ValueError(f"no committed cell of {', '.join(variants)} in {_names(cells)}; run `mgu table` first")
    rows = {}
    for variant, seeds in found.items():
        pooled_rollouts = [r for cell in seeds.values() for r in cell["rollouts"]]
        failures = failure_counts(pooled_rollouts)
        per_seed = {s: summarise(seeds[s]["rollouts"]) for s in sorted(seeds)}
        rows[variant] = {
            "seeds": sorted(seeds),
            **row_summary(list(per_seed.values())),
            "tasks_per_seed": {s: {t: x["k"] for t, x in summary["tasks"].items()} for s, summary in per_seed.items()},
            "failures": failures, "failures_total": sum(failures.values()),
            "kl_activity": {s: kl_activity(seeds[s]["metrics"]) for s in sorted(seeds) if seeds[s]["metrics"]},
            "view_gap": {s: seeds[s]["metrics"][-1].get("view_gap_median") for s in sorted(seeds)
                         if seeds[s]["metrics"] and seeds[s]["metrics"][-1].get("view_gap_median") is not None},
            "made_on": {s: {k: seeds[s]["cell"].get(k) for k in ("dataset_fingerprint", "machine")}
                        for s in sorted(seeds)},
        }
    comparisons = {}
    tests = len([v for v in variants if v != REFERENCE])  # every planned comparison, run yet or not
    if REFERENCE in found:
        reference = outcomes_of({s: c["rollouts"] for s, c in found[REFERENCE].items()})
        for variant in (v for v in found if v != REFERENCE):
            result = paired_bootstrap(outcomes_of({s: c["rollouts"] for s, c in found[variant].items()}),
                                      reference, draws=draws)
            comparisons[variant] = dict(result, verdict=verdict(result, tests))
            if variant in PAPER_TABLE1:
                comparisons[variant]["paper_reading"] = paper_reading(variant, comparisons[variant])
    return {"cells": _names(cells), "reference": REFERENCE, "rows": rows, "comparisons": comparisons,
            "rule": {"alpha": ALPHA, "bonferroni_over": tests, "match_within": MATCH}}


def markdown(record: dict, command: str) -> str:
    # Long on purpose: the report's sections in the order they are read, one after the other.
    rows, comparisons = record["rows"], record["comparisons"]
    label = lambda v: ROW_LABELS.get(v, v)  # noqa: E731
    lines = ["# The three-seed study: results\n", f"Command: `{command}` (reads only the committed cells)\n",
             "## Success per row\n",
             "Evaluation seeds, pooled over training seeds: k/n and the Wilson 95 % interval; then each "
             "training seed's overall rate, and their mean ± sd.\n",
             "| Row | seeds | overall | 95 % CI | per seed | mean ± sd | paper (real robot) |",
             "|---|---|---|---|---|---|---|"]
    for v, r in rows.items():
        lo, hi = r["overall"]["wilson95"]
        per_seed = " / ".join(f"{100 * x:.0f}" for x in r["overall_rate_per_seed"])
        spread = f"{100 * r['overall_mean']:.0f} ± {100 * r['overall_sd']:.0f}" if len(r["seeds"]) > 1 else "–"
        lines.append(f"| {label(v)} | {len(r['seeds'])} | {r['overall']['k']}/{r['overall']['n']} "
                     f"({100 * r['overall']['rate']:.0f} %) | [{100 * lo:.0f}, {100 * hi:.0f}] | {per_seed} | {spread} | "
                     f"{_paper_overall(v)} |")
    lines += ["", "Per task: successes pooled over training seeds, then each seed's (of its rollouts per task).\n",
              "| Row | " + " | ".join(TASK_ORDER) + " |", "|---|" + "---|" * len(TASK_ORDER)]
    for v, r in rows.items():
        cells = [f"{r['tasks'][t]['k']}/{r['tasks'][t]['n']} ("
                 + " / ".join(str(r["tasks_per_seed"][s].get(t, 0)) for s in r["seeds"]) + ")"
                 if t in r["tasks"] else "–" for t in TASK_ORDER]
        lines.append(f"| {label(v)} | " + " | ".join(cells) + " |")
    if comparisons:
        lines += ["", f"## Against `{record['reference']}`: paired two-level bootstrap\n",
                  "Difference in success rate (row minus proposed) on the shared evaluation episodes, "
                  "training seeds and episodes resampled (`benchmarks/protocol/paired.py`); verdicts by the rule of "
                  f"[`study.md`](study.md) (holds at p < {ALPHA}/{record['rule']['bonferroni_over']}).\n",
                  "| Row | difference | 95 % interval | p | verdict |", "|---|---|---|---|---|"]
        if any(len(r["seeds"]) < 2 for r in rows.values()):
            lines.insert(-2, "Where a row has one training seed, resampling it changes nothing: the interval then "
                             "holds the episodes' noise only, not the training run's, and is too narrow.\n")
        for v, c in comparisons.items():
            lines.append(f"| {label(v)} | {100 * c['difference']:+.1f} | [{100 * c['low']:+.1f}, "
                         f"{100 * c['high']:+.1f}] | {c['p_value']:.4f} | {c['verdict']} |")
    if any("paper_reading" in c for c in comparisons.values()):
        lines += ["", "## The paper's orderings\n",
                  "The paper's Table I (real robot, 10 trials per task) against this study's paired verdicts: "
                  "*reproduced* where the difference holds with the paper's sign, *reversed* where it holds "
                  f"with the other, *not reproduced* where the rows match within ±{100 * MATCH:.0f} points, "
                  "*not settled* otherwise.\n",
                  "| Row | paper: row / proposed (of 50) | here: row / proposed | reading |", "|---|---|---|---|"]
        reference = rows[record["reference"]]["overall"]
        for v, c in comparisons.items():
            if "paper_reading" in c:
                lines.append(f"| {label(v)} | {sum(PAPER_TABLE1[v])} / {sum(PAPER_TABLE1[record['reference']])} | "
                             f"{100 * rows[v]['overall']['rate']:.0f} % / {100 * reference['rate']:.0f} % | "
                             f"{c['paper_reading']} |")
    lines += ["", "## Where the failures stopped\n",
              "Each failure at the stage after the furthest it got through (`benchmarks/protocol/failures.py`): *reached* is "
              "the tool point within 2 cm of the grasp point, *grasped* both finger pads on the object (which "
              "counts without the former), *lifted* grasped and raised, *placed* at the goal after a lift.\n",
              "| Row | failures | " + " | ".join(STAGE_LABELS) + " |",
              "|---|---|" + "---|" * len(STAGE_LABELS)]
    for v, r in rows.items():
        lines.append(f"| {label(v)} | {r['failures_total']} | " + " | ".join(str(r["failures"][s]) for s in STAGE_LABELS)
                     + " |")
    kl_rows = {v: r["kl_activity"] for v, r in rows.items() if any(a["grad_ratio"] is not None
                                                                  for a in r["kl_activity"].values())}
    if kl_rows:
        lines += ["", "## Is the KL term active (second half of training)?\n",
                  "Median share of (sample, step) pairs below alpha, and median ratio of the KL term's gradient "
                  "norm on the encoders to the action term's, per training seed.\n",
                  "| Row | below alpha | KL / action gradient |", "|---|---|---|"]
        for v, per_seed in kl_rows.items():
            below = " / ".join(_fmt(a["below_alpha"]) for a in per_seed.values())
            ratio = " / ".join(_fmt(a["grad_ratio"]) for a in per_seed.values())
            lines.append(f"| {label(v)} | {below} | {ratio} |")
    gap_rows = {v: r["view_gap"] for v, r in rows.items() if r.get("view_gap")}
    if gap_rows:
        lines += ["", "## Are the views' latents aligned (last epoch)?\n",
                  "Distance from a view's latent mean to the fused latent mean (averaged over the views; "
                  "the median over the last epoch's training samples, `view_gap_median` of `metrics.jsonl`), "
                  "per training seed: what the KL term pulls together (Fig. 5 shows one rollout's latents).\n",
                  "| Row | view-to-fused distance |", "|---|---|"]
        lines += [f"| {label(v)} | {' / '.join(_fmt(g) for g in gaps.values())} |" for v, gaps in gap_rows.items()]
    lines += ["", "## Where each cell was made\n",
              "The dataset's files it trained on (`mgu_policy.training.data.dataset_fingerprint`; the same `mgu demos` "
              "command gives other last digits on another kind of CPU) and the machine.\n",
              "| Cell | dataset fingerprint | machine |", "|---|---|---|"]
    for v, r in rows.items():
        for s, made in r["made_on"].items():
            lines.append(f"| {v}_seed{s} | {made['dataset_fingerprint'] or '–'} | {made['machine'] or '–'} |")
    return "\n".join(lines) + "\n"


def _roots(cells: Path | Sequence[Path]) -> list[Path]:
    """One cells folder or several, as a list."""
    return [cells] if isinstance(cells, Path) else list(cells)


def _names(cells: Path | Sequence[Path]) -> str:
    """The cells folder(s), as the report names them."""
    return ", ".join(map(str, _roots(cells)))


def _paper_overall(variant: str) -> str:
    """The paper's Table I overall for `variant` (successes of 50), or a dash."""
    row = PAPER_TABLE1.get(variant)
    return f"{sum(row)}/50 ({2 * sum(row)} %)" if row else "–"


def _fmt(value: float | None) -> str:
    return "–" if value is None else f"{value:.3g}"


def write_report(cells: Path | Sequence[Path], out: Path, variants: list[str], command: str, draws: int = 10_000) -> dict:
    """Write OUT.md, OUT.json and OUT_failures.png; returns the record."""
    found = read_cells(cells, variants)
    record = study(cells, variants, draws, found)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(dict(record, command=command), indent=1) + "\n")
    out.with_suffix(".md").write_text(markdown(record, command))
    plot_failure_stages({ROW_LABELS.get(v, v): [r for c in seeds.values() for r in c["rollouts"]]
                         for v, seeds in found.items()},
                        out.with_name(out.name + "_failures.png"), "Failures by the stage they stopped at")
    return record


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cells", type=Path, nargs="+", default=[Path("results/table1_cells")],
                   help="committed cells folder(s) of `mgu table` (default results/table1_cells)")
    p.add_argument("--out", type=Path, default=Path("results/study_results"))
    p.add_argument("--variants", nargs="+", default=list(TABLE_ROWS))
    p.add_argument("--draws", type=int, default=10_000, help="bootstrap draws (default 10000)")
    args = p.parse_args(argv)
    command = " ".join(["python -m research.study_report", *(sys.argv[1:] if argv is None else argv)])
    write_report(args.cells, args.out, args.variants, command, args.draws)
    print(args.out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()
