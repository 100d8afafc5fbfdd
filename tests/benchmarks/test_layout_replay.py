"""The privileged open-loop reference: its per-step fit and a replay that succeeds."""

import json

import numpy as np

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
