"""The aiming study's report: every cell's tuning score, gains, read-outs and minutes, and `results/encoders.json`.

    python -m research.encoders_report results/encoders --out results/encoders

Reads the cells `scripts/encoders_study.sh` committed under ``ROOT/<cell>/`` (``tuning.json``,
``summary.json``, ``sensitivity.json``, ``config.json`` and, where present, ``perception.json``)
and applies the rule written in ``results/encoders.md`` before the runs: the winner is the
highest tuning score among cells trained in at most ``--max-minutes`` (45); cells within
``--bar`` (10) points of it are tied, a tie goes to a cell without privileged labels
(``layout_weight`` 0 and no ``pretrain_steps``, not trained on copies with props drawn moved:
``data_rerender.json`` with ``props_cm`` on, which needs the simulator's stored states), then to
the shorter training. Only cells at the paper's budget, ``PAPER_BUDGET`` (36) demonstrations per
task, can win (the goal's budget; ``dataset.json`` in a cell says what it trained on, a cell
without one is read as the study's default data at 36); cells at other budgets are reported beside
them. A second round
(written 02:41 of the fifth session) follows: cells scored on ``CHALLENGE_ROLLOUTS`` (200) tuning
rollouts challenge that winner on the same 200 (its ``tuning200.json``) and replace it with at
least ``--challenge-margin`` (10) more successes, trained in at most ``--max-minutes``; the best
challenger wins, a tie within the margin going to the one without privileged labels. Only
``proposed`` cells can win: another row (e.g. ``mgu_only``) is reported beside them. Writes ``OUT_cells.md`` (the table),
``OUT_minutes.png`` (every cell's tuning score against its minutes of training, the budget drawn)
and ``OUT.json``: ``{"chosen": the winner's encoder, "winner": its cell, "paper_budget": {...},
"object_gain": G, "cells": {...}}``. ``paper_budget`` (the chosen recipe's ``proposed`` at 36
demonstrations per task on the evaluation seeds, pooled over its training seeds) and
``object_gain`` are read from ``ROOT/eval/<cell>-s<seed>/`` when those cells exist, else null:
the evaluation seeds are scored only once the rule has picked a winner on the tuning seeds.
``paper_budget`` also pools the winner's seeds on the tuning seeds (``tuning_pooled``, from each
``ROOT/eval/<cell>-s<seed>/tuning.json``: the two-seed rule of 03:54, thirteenth session, compares
with its seeds 0 and 1), and ``--against CELL`` adds the paired bootstrap of the winner's
evaluation rollouts against another cell's (``against``: a reading, nothing is chosen from it).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

from benchmarks.protocol.paired import outcomes_of, paired_bootstrap
from benchmarks.protocol.stats import wilson


def _read(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.is_file() else None


PAPER_BUDGET = 36  # demonstrations per task of the goal (and of data/noisy_corr)


def dataset_record(data: Path) -> dict:
    """What a cell trained on, from its dataset's manifest: the path and the demonstrations per
    task (distinct recorded episodes, training and validation; re-rendered copies of one count once)."""
    manifest = json.loads((data / "manifest.json").read_text())
    seeds: dict[str, set] = {}
    for episode in manifest["episodes"]:
        seeds.setdefault(episode["task"], set()).add(episode["seed"])
    if not seeds:
        raise ValueError(f"{data}/manifest.json lists no episodes: record the dataset again with `mgu demos`")
    return {"data": str(data), "demonstrations_per_task": min(len(s) for s in seeds.values())}


def sim_rerendered(folder: Path) -> bool:
    """Whether the cell trained on copies drawn with props moved (``props_cm``): a use of the
    simulator's stored states that a real-robot dataset does not allow, counted as privileged."""
    record = _read(folder / "data_rerender.json") or {}
    return record.get("ranges", {}).get("props_cm", 0) > 0


def cell_row(folder: Path) -> dict | None:
    """One finished cell's numbers (None when its tuning score is not there yet)."""
    tuning = _read(folder / "tuning.json")
    if tuning is None:
        return None
    summary, config = _read(folder / "summary.json") or {}, _read(folder / "config.json") or {}
    overall = tuning["summary"]["overall"]
    sensitivity = (_read(folder / "sensitivity.json") or {}).get("summary", {}).get("all", {})
    perception = (_read(folder / "perception.json") or {}).get("cm", {})
    readout = {f"{moment}_{stage}_cm": table[stage]["median"]
               for moment, table in perception.items() for stage in ("hidden", "command") if stage in table}
    rerendered = sim_rerendered(folder)
    return {
        "k": overall["k"], "n": overall["n"], "rate": overall["rate"],
        "per_task": {t: v["rate"] for t, v in tuning["summary"]["tasks"].items()},
        "minutes": round(summary.get("train_seconds", 0.0) / 60, 1),
        "variant": summary.get("variant", "proposed"),
        "encoder": config.get("encoder", "paper"),
        "privileged": (config.get("layout_weight", 0.0) > 0 or config.get("pretrain_steps", 0) > 0
                       or rerendered),
        "sim_rerendering": rerendered,
        "demos_per_task": (_read(folder / "dataset.json") or {}).get("demonstrations_per_task", PAPER_BUDGET),
        "object_gain": sensitivity.get("object_gain"), "arm_gain": sensitivity.get("arm_gain"),
        "reach_gain": sensitivity.get("reach_gain"),
        **readout,
    }


def choose(cells: dict[str, dict], max_minutes: float = 45.0, bar: float = 0.10) -> str | None:
    """The winner by the study's rule (module docstring), or None when no cell qualifies."""
    eligible = {name: c for name, c in cells.items() if c["minutes"] <= max_minutes}
    if not eligible:
        return None
    best = max(c["rate"] for c in eligible.values())
    tied = {name: c for name, c in eligible.items() if best - c["rate"] < bar - 1e-9}
    return min(tied, key=lambda name: (tied[name]["privileged"], tied[name]["minutes"], -tied[name]["rate"], name))


CHALLENGE_ROLLOUTS = 200  # tuning rollouts of a second-round cell (40 per task)


def challenge(cells: dict[str, dict], incumbent: str | None, incumbent_k: int | None,
              max_minutes: float = 45.0, margin: int = 10) -> str | None:
    """The second round (module docstring) among ``cells`` (the candidates: ``proposed`` at the
    paper's budget): the cell that replaces ``incumbent``, whose score on the same 200 rollouts is
    ``incumbent_k``, or ``incumbent`` itself when none does."""
    if incumbent is None or incumbent_k is None:
        return incumbent
    challengers = {name: c for name, c in cells.items() if c["n"] == CHALLENGE_ROLLOUTS
                   and c["minutes"] <= max_minutes and c["k"] >= incumbent_k + margin}
    if not challengers:
        return incumbent
    best = max(c["k"] for c in challengers.values())
    tied = {name: c for name, c in challengers.items() if best - c["k"] < margin}
    return min(tied, key=lambda name: (tied[name]["privileged"], -tied[name]["k"], tied[name]["minutes"], name))


def evaluation_cells(root: Path, cell: str) -> list[tuple[Path, dict]]:
    """The scored evaluation-seed folders of ``cell`` (``ROOT/eval/<cell>-s<seed>/eval.json``), by seed."""
    folders = sorted((root / "eval").glob(f"{cell}-s*")) if (root / "eval").is_dir() else []
    scored = [(f, _read(f / "eval.json")) for f in folders]
    return [(f, e) for f, e in scored if e is not None]


def tuning_pooled(scored: list[tuple[Path, dict]]) -> dict | None:
    """The evaluation cells' seeds pooled on the tuning seeds, where every one was scored there."""
    tunings = [_read(f / "tuning.json") for f, _ in scored]
    if not tunings or any(t is None for t in tunings):
        return None
    k = sum(t["summary"]["overall"]["k"] for t in tunings)
    n = sum(t["summary"]["overall"]["n"] for t in tunings)
    return {"k": k, "n": n, "rate": round(k / n, 4), "per_seed": [t["summary"]["overall"]["k"] for t in tunings],
            "train_seeds": len(tunings)}


def against(root: Path, winner: str | None, others: list[str]) -> dict:
    """The paired bootstrap (`benchmarks.protocol.paired`) of the winner's evaluation rollouts
    minus each other cell's; every training seed of both must hold the same episodes (else a
    ValueError naming the first missing one)."""
    mine = evaluation_cells(root, winner) if winner and others else []
    if not mine:
        return {}
    outcomes = outcomes_of({i: e["rollouts"] for i, (_, e) in enumerate(mine)})
    result = {}
    for other in others:
        theirs = evaluation_cells(root, other)
        if not theirs:
            raise ValueError(f"--against {other}: no scored cell in {root}/eval/{other}-s*/eval.json")
        test = paired_bootstrap(outcomes, outcomes_of({i: e["rollouts"] for i, (_, e) in enumerate(theirs)}))
        result[other] = {k: round(v, 4) if isinstance(v, float) else v for k, v in test.items()}
    return result


def evaluation(root: Path, winner: str | None) -> tuple[dict | None, float | None]:
    """``paper_budget`` and the median object gain of the winner's evaluation-seed cells, if any."""
    if winner is None:
        return None, None
    scored = evaluation_cells(root, winner)
    if not scored:
        return None, None
    k = sum(e["summary"]["overall"]["k"] for _, e in scored)
    n = sum(e["summary"]["overall"]["n"] for _, e in scored)
    minutes = [(_read(f / "summary.json") or {}).get("train_seconds", 0.0) / 60 for f, _ in scored]
    gains = [g for f, _ in scored
             if (g := ((_read(f / "sensitivity.json") or {}).get("summary", {}).get("all", {})).get("object_gain")) is not None]
    budget = {"eval_pooled_rate": round(k / n, 4), "k": k, "n": n, "wilson95": [round(x, 4) for x in wilson(k, n)],
              "train_seeds": len(scored), "train_minutes_median": round(statistics.median(minutes), 1),
              "per_seed": [e["summary"]["overall"]["k"] for _, e in scored], "tuning_pooled": tuning_pooled(scored)}
    return budget, (round(statistics.median(gains), 3) if gains else None)


def markdown(cells: dict[str, dict], winner: str | None) -> str:
    lines = ["| cell | encoder | privileged | demos/task | tuning | per task (LO/PT/BT/LC/LT) | object gain | "
             "arm gain | reach gain | h_t start / approach (cm) | minutes |", "|---" * 11 + "|"]
    for name, c in cells.items():
        per_task = "/".join(f"{round(100 * r)}" for r in c["per_task"].values())
        readout = f"{c.get('start_hidden_cm', '-')} / {c.get('approach_hidden_cm', '-')}"
        gain = "-" if c["object_gain"] is None else f"{c['object_gain']:.2f}"
        arm = "-" if c["arm_gain"] is None else f"{c['arm_gain']:.2f}"
        reach = "-" if c.get("reach_gain") is None else f"{c['reach_gain']:.2f}"
        mark = " (winner)" if name == winner else ""
        if c["variant"] != "proposed":
            mark += f" ({c['variant']})"
        privileged = "sim re-rendering" if c.get("sim_rerendering") else ("yes" if c["privileged"] else "no")
        lines.append(f"| `{name}`{mark} | {c['encoder']} | {privileged} | {c['demos_per_task']} | "
                     f"{c['k']}/{c['n']} | {per_task} | {gain} | {arm} | {reach} | {readout} | {c['minutes']} |")
    return "\n".join(lines) + "\n"


def labelled_cells(cells: dict[str, dict], winner: str | None, minutes: float = 7.0, points: float = 3.5) -> set[str]:
    """The cells the plot names: the winner, then the others by success, each unless it lies within
    ``minutes`` and ``points`` (percentage points) of one already named (so labels do not overlap)."""
    order = sorted(cells, key=lambda n: (n != winner, -cells[n]["rate"], cells[n]["minutes"]))
    named: list[str] = []
    for name in order:
        c = cells[name]
        if all(abs(c["minutes"] - cells[o]["minutes"]) > minutes or abs(100 * (c["rate"] - cells[o]["rate"])) > points
               for o in named):
            named.append(name)
    return set(named)


def plot_minutes(cells: dict[str, dict], winner: str | None, max_minutes: float, path: Path, command: str) -> None:
    """Every cell's tuning success (with its Wilson interval) against its minutes of training."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    labelled = labelled_cells(cells, winner)
    for name, c in sorted(cells.items(), key=lambda kv: kv[1]["minutes"]):
        low, high = wilson(c["k"], c["n"])
        frozen = "frozen" in name
        budget = c["demos_per_task"]
        ax.errorbar(c["minutes"], 100 * c["rate"], yerr=[[100 * (c["rate"] - low)], [100 * (high - c["rate"])]],
                    fmt="o" if budget == PAPER_BUDGET else "s",
                    color="C1" if frozen else ("C3" if c["privileged"] else "C0"), capsize=2,
                    markersize=7 if name == winner else 5,
                    markeredgecolor="C3" if c["privileged"] else None, markeredgewidth=2 if c["privileged"] else None)
        if name not in labelled:
            continue
        label = name + (" (winner)" if name == winner else "") + ("" if budget == PAPER_BUDGET else f" ({budget}/task)")
        ax.annotate(label, (c["minutes"], 100 * c["rate"]),
                    xytext=(4, 3), textcoords="offset points", fontsize=7)
    ax.axvline(max_minutes, color="grey", linestyle="--", linewidth=1)
    ax.text(max_minutes, 2, f" budget {max_minutes:g} min", fontsize=7, color="grey")
    ax.set_xlabel("minutes of training (one torch thread, 2-vCPU machine)")
    ax.set_ylabel("success on the tuning seeds (%)")
    ax.set_ylim(0, 100)
    ax.set_title("Aiming study: success against training minutes\n"
                 "orange: cached-feature steps (frozen encoders); red (or red-edged): privileged labels\n"
                 f"squares: not {PAPER_BUDGET} demonstrations per task; unnamed points crowd a named one "
                 "(every cell: encoders_cells.md)", fontsize=9)
    fig.text(0.01, 0.005, command, fontsize=6, color="grey")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("root", type=Path, help="the study's results folder (results/encoders)")
    p.add_argument("--out", type=Path, required=True, help="output prefix: writes OUT.json and OUT_cells.md")
    p.add_argument("--max-minutes", type=float, default=45.0, help="longest training a winner may take (45)")
    p.add_argument("--bar", type=float, default=0.10, help="score difference below which cells tie (0.10)")
    p.add_argument("--challenge-margin", type=int, default=10,
                   help="successes of 200 by which a second-round cell must beat the winner (10)")
    p.add_argument("--baseline", type=str, action="append", default=[], metavar="NAME=CELL_FOLDER",
                   help="a finished cell from elsewhere that takes part in the choice, e.g. "
                        "recipe=results/recipe/proposed_corrnoise (repeatable)")
    p.add_argument("--against", action="append", default=[], metavar="CELL",
                   help="another cell scored on the evaluation seeds (ROOT/eval/CELL-s*): the paired "
                        "difference of the winner's rollouts against its, reported (repeatable)")
    args = p.parse_args(argv)
    if not args.root.is_dir():
        p.error(f"no study folder at {args.root}; run scripts/encoders_study.sh first")
    cells = {f.name: row for f in sorted(args.root.iterdir())
             if f.is_dir() and f.name not in ("eval", "reference") and (row := cell_row(f)) is not None}
    for item in args.baseline:
        name, sep, folder = str(item).partition("=")
        row = cell_row(Path(folder)) if sep else None
        if row is None:
            p.error(f"--baseline {item}: give NAME=FOLDER of a finished cell (its tuning.json)")
        cells[name] = row
    if not cells:
        p.error(f"{args.root} holds no finished cell (no <cell>/tuning.json)")
    candidates = {name: c for name, c in cells.items()  # another row or budget is reported, never chosen
                  if c["variant"] == "proposed" and c["demos_per_task"] == PAPER_BUDGET}
    first_round = {name: c for name, c in candidates.items() if c["n"] != CHALLENGE_ROLLOUTS}
    winner = choose(first_round, args.max_minutes, args.bar)
    on_200 = _read(args.root / winner / "tuning200.json") if winner else None
    winner = challenge(candidates, winner, on_200["summary"]["overall"]["k"] if on_200 else None,
                       args.max_minutes, args.challenge_margin)
    budget, gain = evaluation(args.root, winner)
    try:
        paired = against(args.root, winner, args.against)
    except ValueError as e:
        p.error(str(e))
    command = " ".join(["python -m research.encoders_report", *(sys.argv[1:] if argv is None else argv)])
    report = {"command": command, "chosen": cells[winner]["encoder"] if winner else None, "winner": winner,
              "paper_budget": budget, "object_gain": gain, "against": paired, "cells": cells}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    Path(f"{args.out}.json").write_text(json.dumps(report, indent=1) + "\n")
    text = markdown(cells, winner)
    Path(f"{args.out}_cells.md").write_text(text)
    plot_minutes(cells, winner, args.max_minutes, Path(f"{args.out}_minutes.png"), command)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
