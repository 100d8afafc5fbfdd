"""What `mgu table` (`table_run`) is made of: train or reuse one row's run (`train_row`), summarise a row, write the table."""

from __future__ import annotations

import csv
import json
import statistics
from pathlib import Path

from benchmarks.protocol.floors import FLOOR_LABELS
from benchmarks.protocol.stats import pooled, summarise
from benchmarks.study.paper import PAPER_TABLE1, ROW_LABELS, TASK_ORDER
from kitchen_sim.dataset import atomic_write_text
from kitchen_sim.lock import folder_lock
from kitchen_sim.progress import progress_bar


def train_row(data: Path, variant: str, run: Path, epochs: int | None, seed: int, device: str,
              selection_rollouts: int, eval_every: int, overrides: dict | None = None, progress: bool = True,
              attempt_of: str | None = None, keep: str = "best") -> Path:
    """Train one variant into `run` unless a finished run is there (resumes an unfinished one).

    `keep` is `mgu_policy.training.loop.train`'s: "best" (selected) or "final" (the last epoch's weights).

    `attempt_of` names the piece of work this training is an attempt of (a Dask task's key): a
    lock on `run` left by an earlier attempt is taken over, on any host (`kitchen_sim.lock`).
    """
    from benchmarks.protocol.selection import make_eval_fn
    from kitchen_sim.layout_frames import dataset_pretrain_fn
    from kitchen_sim.layout_targets import episode_layout_targets
    from mgu_policy.training.loop import train

    done = finished_run(run)
    if done is not None:
        _check_same_run(run, done, data, variant, epochs, overrides or {}, keep)
        if epochs is None or done.get("epochs") == epochs:
            return run
    from kitchen_sim.dataset import manifest_recording, read_manifest

    protocol = manifest_recording(read_manifest(Path(data))).protocol  # select on the data's own layouts
    eval_fn = make_eval_fn(selection_rollouts, protocol=protocol) if selection_rollouts > 0 else None
    with folder_lock(run, f"training {variant} into {run}", attempt_of):
        train(data, variant, run, epochs=epochs, seed=seed, device=device, eval_fn=eval_fn,
              eval_every=eval_every, overrides=overrides, progress=progress_bar if progress else False,
              keep=keep, layout_fn=episode_layout_targets,
              pretrain_fn=dataset_pretrain_fn(data))
    return run


def finished_run(run: Path) -> dict | None:
    """The summary of a finished training in `run` (summary and best weights written), else None."""
    if (run / "summary.json").is_file() and (run / "best" / "model.safetensors").is_file():
        return json.loads((run / "summary.json").read_text())
    return None


def wanted_config(data: Path, variant: str, epochs: int | None, overrides: dict | None = None) -> dict:
    """The whole config (JSON values) that training `variant` on `data` would use now."""
    from mgu_policy.mgu.config import config_to_dict
    from mgu_policy.training.data import read_meta
    from mgu_policy.variants import make_config

    fields = dict(overrides or {}, **({"epochs": epochs} if epochs is not None else {}))
    return json.loads(json.dumps(config_to_dict(make_config(variant, read_meta(data), **fields))))


def _check_same_run(run: Path, done: dict, data: Path, variant: str, epochs: int | None,
                    overrides: dict, keep: str = "best") -> None:
    """A finished run in `run` is only reused if it is the variant asked for, with the whole
    config that would be trained now (epochs may grow: training resumes) and the same dataset."""
    from mgu_policy.mgu.config import config_to_dict
    from mgu_policy.registry import config_from_dict
    from mgu_policy.training.data import dataset_fingerprint

    differ = []
    if done.get("variant") != variant:
        differ.append(f"variant={done.get('variant')!r} (asked {variant!r})")
    else:
        wanted = wanted_config(data, variant, epochs, overrides)
        saved = done.get("config", {})
        try:  # fields added since the run was saved take their defaults, as on resume
            saved = json.loads(json.dumps(config_to_dict(config_from_dict(saved))))
        except (ValueError, TypeError, KeyError):
            pass  # compared as recorded: any difference is reported below
        differ += [f"{k}={saved.get(k)!r} (asked {wanted.get(k)!r})" for k in sorted(set(saved) | set(wanted))
                   if k != "epochs" and saved.get(k) != wanted.get(k)]
    kept = "final" if done.get("selected_by") == "final" else "best"
    if kept != keep:
        differ.append(f"checkpoint kept by {kept!r} (asked {keep!r})")
    fingerprint = dataset_fingerprint(data)
    if done.get("dataset_fingerprint") != fingerprint:
        differ.append(f"dataset {done.get('dataset_fingerprint') or 'unrecorded'} "
                      f"(asked {data}, fingerprint {fingerprint})")
    if differ:
        raise ValueError(f"{run} holds a finished run with {', '.join(differ)}; "
                         f"use a new --out/--runs folder, or delete {run} to retrain it")


def row_summary(per_seed: list[dict]) -> dict:
    """Pool the rollouts of K training seeds of one row; mean and sd of the overall rate."""
    tasks = {task: pooled(s["tasks"][task] for s in per_seed if task in s["tasks"]) for task in TASK_ORDER}
    tasks = {task: summary for task, summary in tasks.items() if summary["n"]}
    rates = [s["overall"]["rate"] for s in per_seed]
    return {"tasks": tasks, "overall": pooled(tasks.values()),
            "train_seeds": len(per_seed), "overall_rate_per_seed": rates,
            "overall_mean": statistics.mean(rates) if rates else 0.0,
            "overall_sd": statistics.stdev(rates) if len(rates) > 1 else 0.0}


def write_table(rows: dict[str, dict], out: Path, command: str, meta: dict) -> list[Path]:
    """Write `out`.md / .csv / .json from row summaries (variant -> row_summary)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out.with_suffix(".json"), json.dumps({"command": command, **meta, "rows": rows}, indent=1))
    with open(out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["variant", *[f"{t}_k" for t in TASK_ORDER], "n_per_task", "overall_rate",
                    "overall_lo95", "overall_hi95", "train_seeds", "overall_sd"])
        for v, r in rows.items():
            n = max((r["tasks"][t]["n"] for t in r["tasks"]), default=0)
            w.writerow([v, *[r["tasks"].get(t, {}).get("k", "") for t in TASK_ORDER], n,
                        f"{r['overall']['rate']:.4f}", f"{r['overall']['wilson95'][0]:.4f}",
                        f"{r['overall']['wilson95'][1]:.4f}", r.get("train_seeds", 1), f"{r.get('overall_sd', 0):.4f}"])
    lines = ["# Table I in simulation\n", f"Command: `{command}`\n"]
    for key, value in meta.items():
        lines.append(f"- {key}: {value}")
    several_seeds = any(r.get("train_seeds", 1) > 1 for r in rows.values())
    lines += ["", "Ours: successes k/n per task, overall % with its Wilson 95 % interval"
              + (" and mean ± sd over training seeds." if several_seeds else ".")
              + " Paper: real-robot Table I (10 trials per task).", ""]
    head = ("| Model | " + " | ".join(t.replace("_", " ") for t in TASK_ORDER)
            + " | Overall (ours) | 95 % CI | Paper overall |")
    lines += [head, "|" + "---|" * (len(TASK_ORDER) + 4)]
    for v, r in rows.items():
        cells = [f"{r['tasks'][t]['k']}/{r['tasks'][t]['n']}" if t in r["tasks"] else "–" for t in TASK_ORDER]
        paper = PAPER_TABLE1.get(v)
        paper_cells = [f" ({p}/10)" for p in paper] if paper else [""] * len(TASK_ORDER)
        cells = [c + p for c, p in zip(cells, paper_cells, strict=True)]
        lo, hi = r["overall"]["wilson95"]
        overall = f"{100 * r['overall']['rate']:.0f} %"
        if r.get("train_seeds", 1) > 1:
            overall += f" ({100 * r['overall_mean']:.0f} ± {100 * r['overall_sd']:.0f})"
        paper_overall = f"{100 * sum(paper) / 50:.0f} %" if paper else "–"
        label = (f"{v} (external)" if r.get("external") else FLOOR_LABELS[v] if r.get("reference")
                 else ROW_LABELS.get(v, v))
        lines.append(f"| {label} | " + " | ".join(cells)
                     + f" | {overall} | [{100 * lo:.0f}, {100 * hi:.0f}] | {paper_overall} |")
    lines.append("\nCells read `ours (paper)`." + (
        " The blind floor replays each task's mean training demonstration without looking; the expert reads "
        "the true state: a learned row is read against both." if any(r.get("reference") for r in rows.values()) else ""))
    errors = {v: r["overall"].get("errors", 0) for v, r in rows.items()}
    if any(errors.values()):
        lines.append("Rollouts that ended in a policy error (counted as failures): "
                     + ", ".join(f"{v} {e}" for v, e in errors.items() if e) + ".")
    atomic_write_text(out.with_suffix(".md"), "\n".join(lines) + "\n")
    return [out.with_suffix(s) for s in (".md", ".csv", ".json")]


__all__ = ["row_summary", "summarise", "train_row", "write_table"]
