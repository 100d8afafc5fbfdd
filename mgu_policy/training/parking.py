"""Park an unfinished training run in git, so that another machine resumes it exactly.

A run folder of :func:`mgu_policy.training.loop.train` resumes from ``training_state/state.pt`` (model,
optimiser, schedule, data-order generators). That folder lives in ``runs/``, which git ignores,
so a training longer than one session resumes only on the machine that holds it. Parking copies
what the resume needs (the state, ``config.json``, ``metrics.jsonl``, ``train_command.json`` and
``best/`` when there is one; ``last/`` is rewritten every epoch) into a folder to commit, and
restoring copies it back; ``mgu train`` with the same command then goes on where it stopped and
refuses another config or another dataset as it always does. Usage::

    python -m mgu_policy.training.parking park RUN PARKED      # RUN may still be training
    python -m mgu_policy.training.parking restore PARKED RUN   # RUN must not exist yet
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from datetime import UTC, datetime
from pathlib import Path

import torch

from mgu_policy.training.state import STATE_FILE

RECORD = "parked.json"
"""What a parked folder says about itself: the epoch its state was saved at, of how many."""

_FILES = ("config.json", "metrics.jsonl", "train_command.json")


def park(run: str | Path, parked: str | Path) -> dict:
    """Copy RUN's resumable state into PARKED (replaced whole, never left half-written).

    The state is copied before the metrics, and the metrics are cut to the state's epoch
    (``mgu train`` writes an epoch's metrics line before its state), so a park taken while the
    run trains is consistent.

    Returns:
        the record written to ``PARKED/parked.json``.

    Raises:
        FileNotFoundError: RUN holds no training state.
        ValueError: RUN has finished (its results are what to keep, not its state), or its state
            is unreadable.
    """
    run, parked = Path(run), Path(parked)
    state = run / STATE_FILE
    if not state.is_file():
        raise FileNotFoundError(f"{run} holds no {STATE_FILE}: not a run folder of `mgu train`, "
                                "or it has not finished an epoch yet")
    summary = run / "summary.json"
    if summary.is_file() and json.loads(summary.read_text()).get("status") == "completed":
        raise ValueError(f"{run} has finished training: keep its results, there is nothing to resume")
    tmp = parked.with_name(parked.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / STATE_FILE).parent.mkdir(parents=True)
    shutil.copy2(state, tmp / STATE_FILE)
    try:
        saved = json.loads(torch.load(tmp / STATE_FILE, map_location="cpu", weights_only=True)["run"])
    except Exception as err:
        shutil.rmtree(tmp)
        raise ValueError(f"{state} is unreadable ({err}); nothing was parked") from err
    for name in _FILES:
        if (run / name).is_file():
            shutil.copy2(run / name, tmp / name)
    _keep_saved_epochs(tmp / "metrics.jsonl", saved["epoch"])
    if (run / "best").is_dir():
        shutil.copytree(run / "best", tmp / "best")
    epochs = json.loads((run / "config.json").read_text()).get("epochs")
    record = {"epoch": saved["epoch"], "epochs": epochs, "dataset": saved.get("dataset"),
              "source": str(run), "parked_at": datetime.now(UTC).isoformat(timespec="seconds")}
    (tmp / RECORD).write_text(json.dumps(record, indent=2) + "\n")
    shutil.rmtree(parked, ignore_errors=True)
    tmp.rename(parked)
    return record


def _keep_saved_epochs(metrics: Path, epoch: int) -> None:
    """Drop the metrics lines past the state's epoch, and a line cut short by a write in progress."""
    if not metrics.is_file():
        return
    kept = []
    for line in metrics.read_text().splitlines():
        try:
            if json.loads(line)["epoch"] <= epoch:
                kept.append(line)
        except (json.JSONDecodeError, KeyError, TypeError):
            continue
    metrics.write_text("".join(line + "\n" for line in kept))


def restore(parked: str | Path, run: str | Path) -> dict:
    """Copy a parked state back into RUN, which ``mgu train`` then resumes.

    Returns:
        the parked record.

    Raises:
        FileNotFoundError: PARKED is not a parked run.
        FileExistsError: RUN exists (resume it, or delete it to take the parked state).
    """
    parked, run = Path(parked), Path(run)
    if not (parked / RECORD).is_file() or not (parked / STATE_FILE).is_file():
        raise FileNotFoundError(f"{parked} is not a parked run (no {RECORD} or {STATE_FILE})")
    if run.exists():
        raise FileExistsError(f"{run} exists: resume it with `mgu train`, or delete it to restore "
                              f"the parked state of {parked}")
    tmp = run.with_name(run.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    run.parent.mkdir(parents=True, exist_ok=True)
    shutil.copytree(parked, tmp, ignore=shutil.ignore_patterns(RECORD))
    tmp.rename(run)
    return json.loads((parked / RECORD).read_text())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mgu_policy.training.parking", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("park", help="copy RUN's resumable state into PARKED (to commit)")
    p.add_argument("run")
    p.add_argument("parked")
    r = sub.add_parser("restore", help="copy PARKED back into RUN (which must not exist)")
    r.add_argument("parked")
    r.add_argument("run")
    args = parser.parse_args(argv)
    try:
        if args.command == "park":
            record = park(args.run, args.parked)
            print(f"parked {args.run} at epoch {record['epoch']} of {record['epochs']} in {args.parked}")
        else:
            record = restore(args.parked, args.run)
            print(f"restored {args.run} from {args.parked} (epoch {record['epoch']} of {record['epochs']})")
    except (FileNotFoundError, FileExistsError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
