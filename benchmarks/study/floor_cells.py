"""The reference rows' committed cells: each floor's rollouts kept beside the learned rows' cells.

`mgu table` commits the blind floor's and the expert's rollouts as `CELLS/floor_<name>/floor.json`
when it first scores them, so a later table (on a fresh machine too, with no rollout cache) reads
them back instead of rolling them out again. A floor cell is reused when its key matches: the row,
the dataset's recipe (for the blind floor, which replays the data), the rollouts per task, the
tasks and the protocol version; the code and data fingerprints are recorded beside it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from benchmarks.protocol.labels import protocol_version
from benchmarks.study.cells import BULKY, key_differences

FLOOR_FILE = "floor.json"


def floor_dir(cells: Path, name: str) -> Path:
    return Path(cells) / f"floor_{name}"


def floor_key(study, name: str) -> dict:
    """What a floor's rollouts depend on besides the code (the expert does not read the data)."""
    from mgu_policy.training.data import dataset_recipe

    return {"row": name, "dataset": dataset_recipe(study.data) if name == "blind" else None,
            "rollouts_per_task": study.rollouts, "tasks": list(study.tasks),
            "protocol_version": protocol_version(study.protocol)}


def reused_floor(cells: Path, study, name: str) -> list[dict] | None:
    """The committed rollouts of floor `name` made with this key, or None."""
    path = floor_dir(cells, name) / FLOOR_FILE
    if not path.is_file():
        return None
    record = json.loads(path.read_text())
    if key_differences(record.get("key") or {}, floor_key(study, name)):
        return None
    return record["rollouts"]


def commit_floor(cells: Path, study, name: str, spec: str, results: list[dict]) -> None:
    """Write floor `name`'s rollouts into `cells`, atomically (a temporary file, then a rename)."""
    from benchmarks.protocol.agents import code_fingerprint
    from mgu_policy.training.data import dataset_fingerprint

    folder = floor_dir(cells, name)
    folder.mkdir(parents=True, exist_ok=True)
    record = {"key": floor_key(study, name), "agent": spec, "code": code_fingerprint(),
              "dataset_fingerprint": dataset_fingerprint(study.data) if name == "blind" else None,
              "rollouts": [{k: v for k, v in r.items() if k not in BULKY} for r in results]}
    tmp = folder / f".{FLOOR_FILE}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    os.replace(tmp, folder / FLOOR_FILE)
