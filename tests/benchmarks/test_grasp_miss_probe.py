"""The missed-grasp probe: every probed episode's first grasp misses, and the expert re-grasps."""

from __future__ import annotations

import json

from benchmarks.grasp_miss_probe import main


def test_the_probe_counts_a_forced_regrasp_and_writes_its_command(tmp_path):
    out = tmp_path / "probe.json"
    assert main(["--seeds", "1", "--tasks", "lid_opening", "--out", str(out)]) == 0
    body = json.loads(out.read_text())
    assert body["command"].startswith("python -m benchmarks.grasp_miss_probe --seeds 1")
    nominal, noisy = body["rows"]
    assert nominal["noise_std"] == 0 and noisy["noise_std"] == 0.03
    assert nominal["regrasped"] == 1, "a missed first grasp makes the expert re-grasp"
    for row in body["rows"]:
        assert row["episodes"] == 1 and row["succeeded_after_regrasp"] <= min(row["succeeded"], row["regrasped"])
