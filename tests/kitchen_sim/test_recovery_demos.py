"""Recovery demonstrations (`mgu demos --noise`): noise on the executed arm targets, the clean
expert command as the label, nominal demos unchanged, one noise level per dataset."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim.dataset import read_manifest, sha256, write_episode
from kitchen_sim.generate import generate
from kitchen_sim.recording import ARM_JOINTS, arm_noise, executed_action, noise_rng, record_episode
from kitchen_sim.seeds import DEMO
from kitchen_sim.validation import validate

NOISE = 0.02


def test_no_noise_records_the_nominal_episode_byte_for_byte(tmp_path, env_pool):
    seed = DEMO.first("lid_closing")
    default = write_episode(tmp_path / "a", record_episode("lid_closing", seed, envs=env_pool))
    zero = write_episode(tmp_path / "b", record_episode("lid_closing", seed, envs=env_pool, noise_std=0.0))
    assert sha256(default) == sha256(zero)
    with h5py.File(zero) as f:
        assert "action_noise_std" not in f.attrs


def test_the_label_is_the_clean_command_and_the_arm_got_it_plus_the_noise(env_pool):
    task, seed = "ball_transport", DEMO.first("ball_transport")
    ep = record_episode(task, seed, render=False, envs=env_pool, noise_std=NOISE)
    assert ep.success and ep.noise_std == NOISE
    # replay: the same seed's noise on the recorded labels reproduces the recorded physics
    env = env_pool.get(task)
    env.reset(seed=seed)
    rng = noise_rng(seed)
    sent = []
    for t, label in enumerate(ep.action):
        assert np.array_equal(env.physics.data.qpos, ep.sim_qpos[t]), f"diverged at step {t}"
        sent.append(executed_action(label, rng.normal(0.0, NOISE, ARM_JOINTS)))
        env.step(sent[-1])
    diff = np.array(sent) - ep.action
    assert np.all(diff[:, ARM_JOINTS:] == 0), "the gripper gets no noise"
    assert 0.5 * NOISE < diff[:, :ARM_JOINTS].std() < 1.5 * NOISE
    # and the labels alone (the expert's clean commands) do not give that trajectory
    env.reset(seed=seed)
    for label in ep.action[:10]:
        env.step(label)
    assert not np.array_equal(env.physics.data.qpos, ep.sim_qpos[10])


def test_the_executed_target_stays_inside_the_joint_limits():
    out = executed_action(C.ACTION_HIGH.copy(), np.full(ARM_JOINTS, 0.5))
    assert np.all(out <= C.ACTION_HIGH) and out[4] == C.ACTION_HIGH[4]


def test_an_unplannable_perturbation_is_a_failed_episode_not_an_error(env_pool, monkeypatch):
    from kitchen_sim import experts
    from kitchen_sim.kinematics import UnreachableError

    calls = {"n": 0}
    real = experts.ScriptedExpert.act

    def flaky(self):
        calls["n"] += 1
        if calls["n"] == 5:
            raise UnreachableError("tool point (0.9, 0, 0) with pitch 1.57 is out of reach")
        return real(self)

    monkeypatch.setattr(experts.ScriptedExpert, "act", flaky)
    ep = record_episode("lid_opening", DEMO.first("lid_opening"), render=False, envs=env_pool, noise_std=NOISE)
    assert not ep.success and "step 4" in ep.error and "out of reach" in ep.error


@pytest.mark.slow
def test_a_noisy_dataset_validates_trains_and_keeps_its_noise_level(tmp_path):
    from benchmarks.study.table import train_row

    data = tmp_path / "noisy"
    summary = generate(data, per_task=2, val_per_task=1, workers=1, progress=False, noise_std=NOISE)
    assert summary["episodes"] == 10 and summary["noise_std"] == NOISE
    assert validate(data) == {} and read_manifest(data)["action_noise_std"] == NOISE
    with h5py.File(next(data.glob("*/episode_*.hdf5"))) as f:
        assert f.attrs["action_noise_std"] == NOISE
    run = train_row(data, "mgu_only", tmp_path / "run", 1, 0, "cpu", 0, 1)
    assert (run / "best" / "model.safetensors").is_file()
    with pytest.raises(ValueError, match="noise 0.02 rad, not noise 0.04 rad"):
        generate(data, per_task=2, val_per_task=1, workers=1, progress=False, noise_std=0.04)


@pytest.mark.parametrize("bad", ["-0.01", "nan", "0.5", "lots"])
def test_the_command_line_refuses_a_bad_noise(bad, tmp_path, capsys):
    from benchmarks.cli.main import main

    with pytest.raises(SystemExit) as exit_:
        main(["demos", "--out", str(tmp_path / "d"), "--noise", bad])
    assert exit_.value.code == 2 and "--noise" in capsys.readouterr().err


def test_an_expert_that_fails_every_seed_is_a_clear_error_not_a_traceback(tmp_path, monkeypatch, capsys):
    import dataclasses

    from benchmarks.cli.main import main
    from kitchen_sim import generate as gen

    monkeypatch.setattr(gen, "DEMO", dataclasses.replace(DEMO, capacity=3))
    monkeypatch.setattr(gen, "_run", lambda job, envs: (job.task, job.seed, False, {"error": "out of reach"}, None))
    code = main(["demos", "--out", str(tmp_path / "d"), "--tasks", "lid_opening", "--per-task", "2",
                 "--val-per-task", "1", "--workers", "1", "--noise", "0.04"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "failed on 3 of the task's 3 demo seeds" in err and "--per-task" in err
    assert not list((tmp_path / "d").rglob("*.hdf5")) and (tmp_path / "d" / gen.FAILURES).is_file()


def test_correlated_noise_has_the_asked_std_and_correlation_and_white_noise_has_none():
    for corr, lag1 in ((0.0, 0.0), (8.0, np.exp(-1 / 8))):
        draws = arm_noise(np.random.default_rng(0), 0.03, corr)
        z = np.array([next(draws) for _ in range(20000)])
        assert z.shape == (20000, ARM_JOINTS) and abs(z.std() - 0.03) < 0.003
        rho = np.mean([np.corrcoef(z[1:, j], z[:-1, j])[0, 1] for j in range(ARM_JOINTS)])
        assert abs(rho - lag1) < 0.03


def test_a_correlated_noise_episode_replays_from_its_seed_and_records_its_correlation(tmp_path, env_pool):
    task, seed = "lid_transport", DEMO.first("lid_transport")
    ep = record_episode(task, seed, render=False, envs=env_pool, noise_std=0.03, noise_corr_steps=8)
    assert ep.noise_corr_steps == 8
    env = env_pool.get(task)
    env.reset(seed=seed)
    draws = arm_noise(noise_rng(seed), 0.03, 8)
    for t, label in enumerate(ep.action):
        assert np.array_equal(env.physics.data.qpos, ep.sim_qpos[t]), f"diverged at step {t}"
        env.step(executed_action(label, next(draws)))
    ep.images = {c: np.zeros((len(ep.action), 2, 2, 3), np.uint8) for c in C.CAMERAS}
    with h5py.File(write_episode(tmp_path, ep)) as f:
        assert f.attrs["action_noise_corr_steps"] == 8 and f.attrs["action_noise_std"] == 0.03


def test_a_noise_correlation_needs_noise_and_one_dataset_holds_one_correlation(tmp_path, monkeypatch, capsys):
    from benchmarks.cli.main import main
    from kitchen_sim import generate as gen

    assert main(["demos", "--out", str(tmp_path / "d"), "--noise-corr", "8"]) == 2
    assert "a noise correlation needs noise" in capsys.readouterr().err
    monkeypatch.setattr(gen, "_run", lambda job, envs: (job.task, job.seed, False, {}, None))
    (tmp_path / "w").mkdir()
    (tmp_path / "w" / "manifest.json").write_text('{"action_noise_std": 0.03, "episodes": []}')
    with pytest.raises(ValueError, match="noise 0.03 rad, not noise 0.03 rad AR.1. over 8 steps"):
        generate(tmp_path / "w", per_task=2, val_per_task=1, workers=1, progress=False, noise_std=0.03,
                 noise_corr_steps=8)
