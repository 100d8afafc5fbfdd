"""`mgu video --run RUN`: a policy's rollout as a video, end to end through the command line."""

from __future__ import annotations

import numpy as np

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli.main import main
from mgu_policy import checkpoint
from mgu_policy.variants import build_policy, make_config
from tests.mgu_policy.export_helpers import STATS_MEAN, STATS_STD


def test_mgu_video_rolls_out_a_run_and_writes_its_video(tmp_path, capsys):
    policy = build_policy(make_config("mgu_only"))  # the kitchen's cameras, untrained
    policy.set_action_stats(STATS_MEAN, STATS_STD.astype(np.float32))
    checkpoint.save(policy, tmp_path / "run" / "best")
    out = tmp_path / "v.gif"
    assert main(["video", "--run", str(tmp_path / "run"), "--task", "lid_opening", "--rollout-seed", "1000000",
                 "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000 and f"wrote {out}" in capsys.readouterr().out
