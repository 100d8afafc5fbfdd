"""A training run's determinism and resume: the seeds, every RNG's state, and the saved training state.

`save_state` writes the model, optimiser, schedule, data and augmentation generators, every RNG
and the run's counters to `RUN/training_state/state.pt`; `resume` restores them exactly, so that a
run killed at any point and started again trains the same weights, bit for bit.
"""

from __future__ import annotations

import json
import random
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mgu_policy.files import atomic_write
from mgu_policy.mgu.config import config_to_dict
from mgu_policy.policy import Policy
from mgu_policy.registry import load_config

STATE_FILE = "training_state/state.pt"
RUN_FOLDERS = (".", "training_state", "last", "best")  # where a run writes through temporary files


def remove_stale_temporaries(out: Path) -> None:
    """Delete the temporary files (`.NAME.*.tmp`) a killed run left in its folders: `kill -9` in the
    middle of a write leaves one that the dying process cannot remove. Called when a run (re)starts,
    under its folder's lock, so that no live writer owns them."""
    for folder in RUN_FOLDERS:
        for stale in (out / folder).glob(".*.tmp"):
            stale.unlink(missing_ok=True)


def seed_everything(seed: int) -> None:
    """Seed Python's, numpy's and torch's global generators."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def _rng_states() -> dict[str, Any]:
    kind, keys, pos, has_gauss, cached = np.random.get_state()
    states = {"python": random.getstate(), "torch": torch.get_rng_state(),
              "numpy": (kind, torch.from_numpy(keys.astype(np.int64)), pos, has_gauss, cached)}
    if torch.cuda.is_available():
        states["cuda"] = torch.cuda.get_rng_state_all()
    return states


def _set_rng_states(states: dict[str, Any]) -> None:
    random.setstate(states["python"])
    torch.set_rng_state(states["torch"])
    kind, keys, pos, has_gauss, cached = states["numpy"]
    np.random.set_state((kind, keys.numpy().astype(np.uint32), pos, has_gauss, cached))
    if "cuda" in states and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(states["cuda"])


@contextmanager
def preserved_rng() -> Iterator[None]:
    """Run the block and put every RNG back as it was (closed-loop checks must not shift training)."""
    states = _rng_states()
    try:
        yield
    finally:
        _set_rng_states(states)


def save_state(out: Path, policy: Policy, optimizer: torch.optim.Optimizer,
                scheduler: torch.optim.lr_scheduler.LRScheduler,
                generators: dict[str, torch.Generator], run: dict, average: Any = None) -> None:
    """Write everything `resume` needs, atomically (the weight average too, when there is one)."""
    state = {"model": policy.state_dict(), "optimizer": optimizer.state_dict(),
             "scheduler": scheduler.state_dict(),
             "generators": {k: g.get_state() for k, g in generators.items()},
             "rng": _rng_states(), "run": json.dumps(run)}
    if average is not None:
        state["average"] = average.state_dict()
    atomic_write(out / STATE_FILE, lambda f: torch.save(state, f), binary=True)


def resume(out: Path, config: Any, policy: Policy, optimizer: torch.optim.Optimizer,
            scheduler: torch.optim.lr_scheduler.LRScheduler,
            generators: dict[str, torch.Generator], average: Any = None) -> dict:
    """Restore a run from `out/training_state` into the given objects (and `average`, a
    :class:`~mgu_policy.training.weight_average.WeightAverage`, when given); returns its counters.

    Raises:
        ValueError: the run was made with another config, or its state is unreadable.
    """
    # rebuilt, so that a field added since the run began compares as its default
    saved = config_to_dict(load_config(out / "config.json"))
    now = config_to_dict(config)
    changed = sorted(k for k in set(saved) | set(now)
                     if k != "epochs" and saved.get(k) != now.get(k))
    if changed:
        raise ValueError(f"{out} holds a run with a different config (fields {changed}); "
                         "resume with the same variant and overrides, or use a new --out")
    try:
        state = torch.load(out / STATE_FILE, map_location="cpu", weights_only=True)
    except Exception as err:
        raise ValueError(f"{out / STATE_FILE} is unreadable ({err}); delete the "
                         "training_state folder to start over") from err
    policy.load_state_dict(state["model"])
    optimizer.load_state_dict(state["optimizer"])
    if "scheduler" in state:  # absent in states saved before the schedule existed (constant lr)
        scheduler.load_state_dict(state["scheduler"])
    for name, g in generators.items():
        g.set_state(state["generators"][name])
    if average is not None:
        if "average" not in state:
            raise ValueError(f"{out / STATE_FILE} holds no weight average; delete the training_state folder to start over")
        average.load_state_dict(state["average"])
    _set_rng_states(state["rng"])
    run = json.loads(state["run"])
    lines = (out / "metrics.jsonl").read_text().splitlines()
    kept = [ln for ln in lines if ln and json.loads(ln)["epoch"] <= run["epoch"]]
    (out / "metrics.jsonl").write_text("".join(ln + "\n" for ln in kept))
    return run
