"""The missed-grasp probe: every probed episode's first grasp misses, and the expert re-grasps."""

from __future__ import annotations

import json

from research.grasp_miss_probe import main


def test_the_probe_counts_a_forced_regrasp_and_writes_its_command(tmp_path):
    out = tmp_path / "probe.json"
    assert main(["--seeds", "1", "--tasks", "lid_opening", "--out", str(out)]) == 0
    body = json.loads(out.read_text())
    assert body["command"].startswith("python -m research.grasp_miss_probe --seeds 1")
    nominal, noisy = body["rows"]
    assert nominal["noise_std"] == 0 and noisy["noise_std"] == 0.03
    assert nominal["regrasped"] == 1, "a missed first grasp makes the expert re-grasp"
    for row in body["rows"]:
        assert row["episodes"] == 1 and row["succeeded_after_regrasp"] <= min(row["succeeded"], row["regrasped"])


def test_the_dataset_count_finds_the_pushed_off_and_regrasped_episodes(tmp_path, capsys):
    from kitchen_sim.generate import generate

    data = tmp_path / "miss"
    generate(data, per_task=2, val_per_task=1, tasks=["lid_opening"], workers=1, progress=False, grasp_miss_rate=1.0)
    assert main(["--dataset", str(data)]) == 0
    counts = json.loads(capsys.readouterr().out)["lid_opening"]
    assert counts["episodes"] == 2 and counts["pushed_off"] == 2 and counts["regrasped"] >= 1
