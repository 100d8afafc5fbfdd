"""A plug-in floor: the mean demonstration of the episode's task, replayed open loop (images ignored).

    mgu eval --policy examples/mean_replay.py:MeanReplay --policy-arg data=data/kitchen --out floor.json

It knows each task's average motion and nothing of where the objects lie in this episode, so
every learned policy should beat it. It reads the episode files as docs/dataset_format.md
describes them, with h5py, and needs nothing of this project.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np


class MeanReplay:
    """Per task, the step-by-step mean of the training demonstrations' actions.

    Args:
        data: a dataset folder written by `mgu demos`; the episodes of its training split are averaged.
    """

    def __init__(self, data: str):
        root = Path(data)
        if not (root / "manifest.json").is_file():
            raise FileNotFoundError(f"{root} holds no manifest.json: give data=DIR, a folder written by `mgu demos`")
        episodes = json.loads((root / "manifest.json").read_text())["episodes"]
        actions: dict[str, list[np.ndarray]] = {}
        for episode in episodes:
            if episode["split"] == "train":
                with h5py.File(root / episode["file"], "r") as f:
                    actions.setdefault(episode["task"], []).append(f["action"][:])
        self.data = root
        self.means = {task: np.mean(runs, axis=0) for task, runs in actions.items()}  # (T, 5) per task
        self.plan, self.step = None, 0

    def reset(self, task: str) -> None:
        if task not in self.means:
            raise ValueError(f"{self.data} has no training demonstrations of {task}; record some with `mgu demos`")
        self.plan, self.step = self.means[task], 0

    def act(self, observation: dict) -> np.ndarray:
        action = self.plan[min(self.step, len(self.plan) - 1)]
        self.step += 1
        return action
