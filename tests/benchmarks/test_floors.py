"""The reference rows: the blind floor replays the mean training demonstration; names are reserved."""

from __future__ import annotations

import json
import re
from types import SimpleNamespace

import h5py
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.protocol.agents import agent_fingerprint, make_agent
from benchmarks.protocol.floors import MeanReplayAgent, floor_specs, mean_demonstrations


def _train_actions(data, task):
    manifest = json.loads((data / "manifest.json").read_text())
    out = []
    for episode in manifest["episodes"]:
        if episode["split"] == "train" and episode["task"] == task:
            with h5py.File(data / episode["file"], "r") as f:
                out.append(f["action"][:])
    return out


def test_the_blind_floor_replays_each_steps_mean_over_the_episodes_that_last_that_long(small_dataset):
    means = mean_demonstrations(small_dataset)
    for task, plan in means.items():
        runs = _train_actions(small_dataset, task)
        assert plan.shape == (max(len(a) for a in runs), 5)
        first = np.mean([a[0] for a in runs], axis=0)
        np.testing.assert_allclose(plan[0], first, rtol=1e-6)
    agent = make_agent(floor_specs(small_dataset)["blind"])
    assert isinstance(agent, MeanReplayAgent)
    agent.begin(SimpleNamespace(task=SimpleNamespace(name="lid_opening")))
    plan = means["lid_opening"]
    replayed = [agent.act({}) for _ in range(len(plan) + 3)]
    np.testing.assert_array_equal(replayed[: len(plan)], plan)
    np.testing.assert_array_equal(replayed[-1], plan[-1])  # past its end it holds the last command


def test_the_floor_names_its_missing_data_and_task(tmp_path, small_dataset):
    with pytest.raises(FileNotFoundError, match="manifest.json"):
        make_agent(f"blind:{tmp_path}")
    agent = MeanReplayAgent(small_dataset)
    agent.means.pop("ball_transport")
    with pytest.raises(ValueError, match="no training demonstrations of ball_transport"):
        agent.begin(SimpleNamespace(task=SimpleNamespace(name="ball_transport")))


def test_the_floors_fingerprint_follows_the_dataset(tmp_path, small_dataset):
    import shutil

    other = tmp_path / "other"
    shutil.copytree(small_dataset, other)
    assert agent_fingerprint(f"blind:{small_dataset}") == agent_fingerprint(f"blind:{other}")  # same files
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["episodes"] = manifest["episodes"][1:]
    (other / "manifest.json").write_text(json.dumps(manifest))
    assert agent_fingerprint(f"blind:{small_dataset}") != agent_fingerprint(f"blind:{other}")


@pytest.mark.parametrize("name", ["blind", "expert"])
def test_an_extra_row_may_not_take_a_reference_rows_name(name):
    from benchmarks.cli.plugin import extra_specs

    with pytest.raises(ValueError, match=re.escape(f"--extra {name}: that is a reference row")):
        extra_specs([f"{name}=examples/mean_replay.py:MeanReplay"], None, ["proposed"])
