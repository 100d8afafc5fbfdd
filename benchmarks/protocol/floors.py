"""The reference rows of every table: the blind floor (the mean demonstration replayed) and the expert.

A learned row is read against both: *blind* (`blind:DATA`) replays, per task, the step-by-step
mean of the actions of DATA's training demonstrations, open loop, looking at nothing, so it knows
each task's average motion and nothing of this episode's layout; *expert* is the scripted
planner, which reads the simulator's true state (privileged). Both are rolled out by the same
runner on the same seeds and conditions as the learned rows, and cached like them.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from benchmarks.protocol.agent_base import Agent

BLIND_KIND = "blind"
FLOOR_LABELS = {"blind": "blind floor (mean demonstration)", "expert": "expert (privileged)"}


def floor_specs(data: Path, protocol: int = 1) -> dict[str, str]:
    """Row name -> agent spec of the two reference rows, the blind one replaying `data`'s demonstrations.

    Raises:
        ValueError: `data` holds another protocol's episodes (`check_data_protocol`).
    """
    check_data_protocol(Path(data), protocol)
    return {"blind": f"{BLIND_KIND}:{data}", "expert": "expert"}


def check_data_protocol(data: Path, protocol: int) -> None:
    """A ValueError naming both when `data`'s episodes were drawn under another protocol than
    `protocol` (a folder without a manifest passes: reading it names that problem)."""
    from kitchen_sim.dataset import manifest_recording, read_manifest

    if not (Path(data) / "manifest.json").is_file():
        return
    recorded = manifest_recording(read_manifest(Path(data))).protocol
    if recorded != protocol:
        raise ValueError(f"{data} holds protocol {recorded} episodes, and this table scores protocol {protocol}: "
                         f"give --protocol {recorded} (or the data of protocol {protocol})")


def mean_demonstrations(data: Path) -> dict[str, np.ndarray]:
    """Task -> ``(T, 5)``: the mean action at each step over the task's training episodes that
    last that long (a task's longest episode sets T).

    Raises:
        FileNotFoundError: `data` is not a dataset folder.
        ValueError: it has no training episodes.
    """
    root = Path(data)
    if not (root / "manifest.json").is_file():
        raise FileNotFoundError(f"{root} holds no manifest.json: the blind floor replays a dataset written by "
                                "`mgu demos`; give the one the rows were trained on")
    runs: dict[str, list[np.ndarray]] = {}
    for episode in json.loads((root / "manifest.json").read_text())["episodes"]:
        if episode["split"] == "train":
            with h5py.File(root / episode["file"], "r") as f:
                runs.setdefault(episode["task"], []).append(np.asarray(f["action"][:], np.float64))
    if not runs:
        raise ValueError(f"{root} has no training episodes to average for the blind floor")
    means = {}
    for task, actions in runs.items():
        steps = max(len(a) for a in actions)
        total, count = np.zeros((steps, actions[0].shape[1])), np.zeros((steps, 1))
        for a in actions:
            total[:len(a)] += a
            count[:len(a)] += 1
        means[task] = (total / count).astype(np.float32)
    return means


class MeanReplayAgent(Agent):
    """The blind floor: the task's mean demonstration, step by step, whatever the images show."""

    def __init__(self, data: Path):
        self.data = Path(data)
        self.means = mean_demonstrations(self.data)

    def begin(self, env) -> None:
        task = env.task.name
        if task not in self.means:
            raise ValueError(f"{self.data} has no training demonstrations of {task}; the blind floor cannot "
                             "replay it: record some with `mgu demos`")
        self.plan, self.step = self.means[task], 0

    def act(self, obs) -> np.ndarray:
        action = self.plan[min(self.step, len(self.plan) - 1)]
        self.step += 1
        return action
