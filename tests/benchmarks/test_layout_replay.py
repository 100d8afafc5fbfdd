"""The privileged open-loop reference: its per-step fit and a replay that succeeds."""

import json

import numpy as np
import pytest

from kitchen_sim.layout_targets import episode_layout_targets
from research import layout_replay


def test_the_fit_reproduces_a_training_episodes_commands(small_dataset):
    model = layout_replay.LayoutRidge(small_dataset, alpha=1e-9)
    manifest = json.loads((small_dataset / "manifest.json").read_text())
    entry = next(e for e in manifest["episodes"] if e["split"] == "train" and e["task"] == "ball_transport")
    import h5py

    with h5py.File(small_dataset / entry["file"], "r") as f:
        action = f["action"][()]
    layout = episode_layout_targets(small_dataset / entry["file"])[0]
    # one training episode per task: the fit is its mean, so it gives back its commands
    np.testing.assert_allclose(model.commands("ball_transport", layout), action, atol=1e-4)


def test_a_run_writes_one_result_per_noise_level(small_dataset, tmp_path):
    assert layout_replay.main(["--data", str(small_dataset), "--seeds", "2", "--tasks", "pan_transport",
                               "--noise-cm", "0", "3", "--out", str(tmp_path / "r")]) == 0
    result = json.loads((tmp_path / "r.json").read_text())["by_noise_cm"]
    assert set(result) == {"0", "3"} and result["0"]["n"] == 2
    assert "| 0 |" in (tmp_path / "r.md").read_text()


def test_the_replay_runs_under_the_datasets_protocol(small_dataset, tmp_path):
    manifest = json.loads((small_dataset / "manifest.json").read_text())
    assert layout_replay.LayoutRidge(small_dataset).protocol == manifest.get("protocol", 1) == 1
    copy = tmp_path / "p2"
    copy.mkdir()
    for entry in manifest["episodes"]:
        (copy / entry["file"]).parent.mkdir(parents=True, exist_ok=True)
        (copy / entry["file"]).symlink_to(small_dataset / entry["file"])
    (copy / "manifest.json").write_text(json.dumps({**manifest, "protocol": 2}))
    model = layout_replay.LayoutRidge(copy)
    asked = []

    class Envs:
        def get(self, task, protocol=1):
            asked.append(protocol)
            raise StopIteration

    with pytest.raises(StopIteration):  # stopped at the env it asked for
        layout_replay.replay(model, "pan_transport", 0, 0.0, Envs())
    assert model.protocol == 2 and asked == [2]


def test_nearest_replays_the_nearest_training_episodes_commands(small_dataset, tmp_path):
    model = layout_replay.LayoutNearest(small_dataset)
    x, y = model.episodes["lid_opening"]
    assert len(x) == 1  # one training episode per task: any layout gets its commands
    np.testing.assert_array_equal(model.commands("lid_opening", x[0] + 0.05), y[0].astype(np.float32))
    assert layout_replay.main(["--data", str(small_dataset), "--seeds", "1", "--tasks", "lid_opening",
                               "--noise-cm", "0", "--model", "nearest", "--out", str(tmp_path / "n")]) == 0
    assert json.loads((tmp_path / "n.json").read_text())["model"] == "nearest"


def test_nearest_picks_by_standardised_distance():
    model = object.__new__(layout_replay.LayoutNearest)
    x = np.zeros((3, 14))
    x[:, 0] = [0.0, 1.0, 2.0]  # pot_x far apart; ...
    x[:, 1] = [0.0, 0.001, -0.001]  # ... pot_y nearly equal, but it counts in units of its own spread
    y = np.arange(3, dtype=float)[:, None, None] * np.ones((3, 4, 5))
    model.episodes = {"t": (x, y)}
    model.scales = {"t": layout_replay._standardiser(x)}
    query = np.zeros(14)
    query[0], query[1] = 0.9, 0.001
    assert model.commands("t", query)[0, 0] == 1.0
    query[0], query[1] = 1.45, -0.001  # nearer episode 1 in metres, nearer 2 in units of each spread
    assert model.commands("t", query)[0, 0] == 2.0
