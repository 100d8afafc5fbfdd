"""Missed-grasp demonstrations (`mgu demos --grasp-miss`): the executed first grasp pushed off the
object, the clean expert command as the label, the expert's re-grasp recorded, nominal demos
unchanged, one miss rate per dataset."""

from __future__ import annotations

import h5py
import mujoco
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim.dataset import episode_recording, read_manifest, sha256, write_episode
from kitchen_sim.generate import generate
from kitchen_sim.grasp_miss import MAX_OFFSET, MIN_OFFSET, RAMP_STEPS, MissSchedule, miss_offset
from kitchen_sim.kinematics import forward
from kitchen_sim.recording import record_episode
from kitchen_sim.seeds import DEMO
from kitchen_sim.validation import validate


def test_no_miss_rate_records_the_nominal_episode_byte_for_byte(tmp_path, env_pool):
    seed = DEMO.first("ball_transport")
    default = write_episode(tmp_path / "a", record_episode("ball_transport", seed, envs=env_pool))
    zero = write_episode(tmp_path / "b", record_episode("ball_transport", seed, envs=env_pool, grasp_miss_rate=0.0))
    assert sha256(default) == sha256(zero)
    with h5py.File(zero) as f:
        assert "grasp_miss_rate" not in f.attrs and "grasp_miss_offset" not in f.attrs


def test_the_miss_is_a_pure_function_of_the_seed_sideways_and_as_frequent_as_asked():
    seeds = DEMO.seeds("ball_transport", 2000)
    for seed in seeds[:50]:
        offset = miss_offset(seed, 1.0)
        assert offset[2] == 0 and MIN_OFFSET <= np.linalg.norm(offset) <= MAX_OFFSET
        assert np.array_equal(offset, miss_offset(seed, 1.0))
    assert all(miss_offset(seed, 0.0) is None for seed in seeds[:50])
    share = np.mean([miss_offset(seed, 0.3) is not None for seed in seeds])
    assert 0.26 < share < 0.34
    with pytest.raises(ValueError, match=r"grasp miss rate must be in \[0, 1\]"):
        miss_offset(seeds[0], 1.5)


def test_the_offset_comes_in_at_the_descent_holds_to_the_reopen_and_goes_out_after():
    phases = (["rise"] * 2 + ["above_object"] * 3 + ["descend"] * 6 + ["close"] * 3 + ["reopen"] * 3
              + ["reapproach"] * 4 + ["descend"] * 4 + ["close"] * 3 + ["lift"] * 5)
    schedule = MissSchedule()
    w = np.array([schedule.weight(p) for p in phases])
    assert np.all(w[:5] == 0)  # before the first descent
    assert np.allclose(w[5:5 + RAMP_STEPS], np.arange(1, RAMP_STEPS + 1) / RAMP_STEPS)  # ramps in
    assert np.all(w[5 + RAMP_STEPS:17] == 1)  # held through descend, close and reopen
    assert np.all(np.diff(w[17:17 + RAMP_STEPS]) < 0) and np.all(w[17 + RAMP_STEPS - 1:] == 0)  # out, and stays out
    held = MissSchedule()  # the offset grasp held: the offset goes out over the lift
    w = [held.weight(p) for p in ["descend"] * 5 + ["close"] * 3 + ["lift"] * 5]
    assert w[7] == 1 and w[8] < 1 and w[-1] == 0


def _tool_and_ball_xy(env, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the tool point and the ball are in simulator state `qpos`."""
    env.physics.data.qpos[:] = qpos
    mujoco.mj_forward(env.physics.model, env.physics.data)
    return env.physics.tool_pos()[:2], env.physics.pos("ball")[:2]


def test_a_missed_grasp_is_recorded_with_clean_labels_and_the_expert_regrasps(env_pool):
    task, seed = "ball_transport", DEMO.first("ball_transport")
    ep = record_episode(task, seed, render=False, envs=env_pool, grasp_miss_rate=1.0)
    offset = miss_offset(seed, 1.0)
    assert ep.success and ep.grasp_miss_offset == list(offset) and ep.grasp_miss_rate == 1.0
    assert "reopen" in ep.phases and ep.phases.index("reopen") > ep.phases.index("close")
    env = env_pool.get(task)
    env.reset(seed=seed)
    close = ep.phases.index("close") + 2  # the last step of the first close: the offset is fully in
    label_xy = forward(ep.action[close, :4])[0][:2]  # where the label aims the tool
    _, ball_xy = _tool_and_ball_xy(env, ep.sim_qpos[0])  # where the ball was when the expert planned
    arm_xy, _ = _tool_and_ball_xy(env, ep.sim_qpos[close + 1])  # where the arm went
    assert np.linalg.norm(label_xy - ball_xy) < 0.005, "the label is the clean grasp at the ball"
    assert np.linalg.norm(arm_xy - label_xy - offset[:2]) < 0.01, "the arm closed the offset away"
    end_xy, _ = _tool_and_ball_xy(env, ep.sim_qpos[-1])  # and after the re-grasp the arm follows the labels again
    assert np.linalg.norm(end_xy - forward(ep.action[-1, :4])[0][:2]) < 0.01


@pytest.mark.slow
def test_a_missed_grasp_dataset_validates_trains_and_keeps_its_rate(tmp_path):
    from benchmarks.study.table import train_row

    data = tmp_path / "miss"
    summary = generate(data, per_task=2, val_per_task=1, workers=1, progress=False, grasp_miss_rate=0.5)
    assert summary["episodes"] == 10 and summary["grasp_miss_rate"] == 0.5
    assert validate(data) == {} and read_manifest(data)["grasp_miss_rate"] == 0.5
    files = sorted(data.glob("*/episode_*.hdf5"))
    assert all(episode_recording(f).grasp_miss_rate == 0.5 for f in files)
    with h5py.File(files[0]) as f:
        assert "grasp_miss_offset" in f.attrs
    run = train_row(data, "mgu_only", tmp_path / "run", 1, 0, "cpu", 0, 1)
    assert (run / "best" / "model.safetensors").is_file()
    with pytest.raises(ValueError, match="grasp miss rate 0.5, not noise 0.0 rad, grasp miss rate 0.2"):
        generate(data, per_task=2, val_per_task=1, workers=1, progress=False, grasp_miss_rate=0.2)


@pytest.mark.parametrize("bad", ["-0.1", "nan", "1.5", "half"])
def test_the_command_line_refuses_a_bad_miss_rate(bad, tmp_path, capsys):
    from benchmarks.cli.main import main

    with pytest.raises(SystemExit) as exit_:
        main(["demos", "--out", str(tmp_path / "d"), "--grasp-miss", bad])
    assert exit_.value.code == 2 and "--grasp-miss" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()

