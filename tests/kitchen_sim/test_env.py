"""KitchenEnv against its manual and the Gymnasium API: spaces, determinism, bad input,
physics instability."""

from __future__ import annotations

import time
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import TASK_NAMES, KitchenEnv, gym_id, tile_views
from kitchen_sim import constants as C
from kitchen_sim.tasks import STAGES, UnknownTaskError, make_task

EXPECTED_SHAPES = {"top": (48, 48, 3), "side": (48, 64, 3), "hand": (48, 64, 3)}
# check_env's advice to normalise Box actions: the contract is absolute joint targets (rad, m).
ACCEPTED_WARNINGS = ("symmetric and normalized",)


@pytest.fixture(scope="module")
def env():
    e = KitchenEnv("ball_transport")
    yield e
    e.close()


def test_gym_ids_follow_the_task_registry():
    assert TASK_NAMES == C.TASK_NAMES
    assert [gym_id(t) for t in TASK_NAMES] == [
        "KitchenSim/LidOpening-v0", "KitchenSim/PanTransport-v0", "KitchenSim/BallTransport-v0",
        "KitchenSim/LidClosing-v0", "KitchenSim/LidTransport-v0"]
    for t in TASK_NAMES:
        assert gym_id(t) in gym.registry
        assert gym.registry[gym_id(t)].max_episode_steps == C.EPISODE_STEPS


@pytest.mark.parametrize("task", TASK_NAMES)
def test_check_env_passes(task):
    env = gym.make(gym_id(task), render_mode="rgb_array")
    try:
        assert env.unwrapped.task.name == task
        # check_env steps with `action_space.sample()` before it seeds the space itself: seeded
        # here, so that the check is the same every run (an unseeded random action once made the
        # checker warn that a lid_closing step's obs left the observation space; not reproduced
        # in 1,200 random steps since)
        env.unwrapped.action_space.seed(0)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
        other = [str(w.message) for w in caught
                 if not any(a in str(w.message) for a in ACCEPTED_WARNINGS)]
        assert other == []
    finally:
        env.close()


def test_spaces_match_the_contract(env):
    assert env.action_space.shape == (5,) and env.action_space.dtype == np.float32
    assert np.array_equal(env.action_space.low, C.ACTION_LOW)
    assert np.array_equal(env.action_space.high, C.ACTION_HIGH)
    pixels = env.observation_space["pixels"]
    assert list(env.observation_space.spaces) == ["pixels", "agent_pos"]
    assert list(pixels.spaces) == ["top", "side", "hand"]  # gymnasium sorts a dict's keys
    assert list(env.observation_space.sample()["pixels"]) == ["top", "side", "hand"]
    for cam, shape in EXPECTED_SHAPES.items():
        assert pixels[cam].shape == shape and pixels[cam].dtype == np.uint8
    assert env.observation_space["agent_pos"].shape == (5,)
    assert env.observation_space["agent_pos"].dtype == np.float32


def test_observation_shapes_and_dtypes(env):
    obs, info = env.reset(seed=0)
    assert list(obs["pixels"]) == ["top", "side", "hand"]
    for cam, shape in EXPECTED_SHAPES.items():
        image = obs["pixels"][cam]
        assert image.shape == shape and image.dtype == np.uint8
        assert image.std() > 5, f"{cam} looks blank"
    assert obs["agent_pos"].shape == (5,) and obs["agent_pos"].dtype == np.float32
    assert np.allclose(obs["agent_pos"], C.HOME_ACTION, atol=1e-4)  # home keyframe, in action order
    assert env.observation_space.contains(obs)


def test_info_on_every_step_and_truncation_at_60(env):
    obs, info = env.reset(seed=1)
    for k in range(1, C.EPISODE_STEPS + 1):
        assert isinstance(info["is_success"], bool)
        assert list(info["stages"]) == list(STAGES)
        assert all(type(v) is bool for v in info["stages"].values()), info["stages"]
        assert info["task"] == "ball_transport"
        obs, reward, terminated, truncated, info = env.step(C.HOME_ACTION)
        assert info["step"] == k
        assert reward == float(info["is_success"])
        assert not terminated
        assert truncated == (k == C.EPISODE_STEPS)


def test_render_tiles_the_three_views():
    env = KitchenEnv("lid_opening", render_mode="rgb_array")
    try:
        obs, _ = env.reset(seed=2)
        frame = env.render()
        assert frame.shape == (48, 48 + 64 + 64, 3) and frame.dtype == np.uint8
        expected = np.concatenate([obs["pixels"][c] for c in ("top", "side", "hand")], axis=1)
        assert np.abs(frame.astype(int) - expected).mean() < 1
        assert np.array_equal(frame, tile_views(env.render_views()))
    finally:
        env.close()
    assert KitchenEnv("lid_opening").render() is None  # render_mode None


def test_bad_render_mode_is_rejected():
    with pytest.raises(ValueError, match="render_mode"):
        KitchenEnv("lid_opening", render_mode="human")


def test_same_seed_same_actions_same_physics_across_envs(env):
    """A fresh env and a used one (another seed first) replay the same episode bit for bit."""
    fresh = KitchenEnv("ball_transport")
    try:
        env.reset(seed=99)
        for _ in range(3):
            env.step(env.action_space.sample())
        rng = np.random.default_rng(0)
        actions = rng.uniform(C.ACTION_LOW, C.ACTION_HIGH, size=(8, 5)).astype(np.float32)
        obs_a, _ = env.reset(seed=7)
        obs_b, _ = fresh.reset(seed=7)
        assert env.layout == fresh.layout
        for a in actions:
            for cam in C.CAMERAS:
                assert np.abs(obs_a["pixels"][cam].astype(int) - obs_b["pixels"][cam]).mean() < 1
            assert np.array_equal(obs_a["agent_pos"], obs_b["agent_pos"])
            obs_a, *_ = env.step(a)
            obs_b, *_ = fresh.step(a)
            assert np.array_equal(env.physics.data.qpos, fresh.physics.data.qpos)
            assert np.array_equal(env.physics.data.qvel, fresh.physics.data.qvel)
    finally:
        fresh.close()


def test_different_seeds_give_different_layouts(env):
    env.reset(seed=0)
    first = env.layout
    env.reset(seed=1)
    assert env.layout != first


@pytest.mark.parametrize("action, message", [
    (np.zeros(4), "shape"),
    (np.zeros(6), "shape"),
    (np.zeros((5, 1)), "shape"),
    (np.array([0, 0, 0, np.nan, 0.03]), "NaN"),
    (np.array([0, np.inf, 0, 0, 0.03]), "inf"),
    (np.array([0, 0, -np.inf, 0, 0.03]), "inf"),
], ids=["short", "long", "column", "nan", "inf", "-inf"])
def test_bad_action_raises_value_error_and_leaves_state(env, action, message):
    env.reset(seed=3)
    before = env.physics.data.qpos.copy(), env.physics.data.time
    with pytest.raises(ValueError, match=message):
        env.step(action)
    assert np.array_equal(env.physics.data.qpos, before[0]) and env.physics.data.time == before[1]
    _, _, _, _, info = env.step(C.HOME_ACTION)  # still usable, and the bad call did not count
    assert info["step"] == 1


def test_out_of_range_action_is_clipped(env):
    env.reset(seed=3)
    env.step(np.array([10, 10, 10, 10, 1.0], dtype=np.float32))
    assert np.allclose(env.physics._target, C.ACTION_HIGH)


@pytest.mark.parametrize("make", [KitchenEnv, make_task], ids=["KitchenEnv", "make_task"])
def test_unknown_task_lists_valid_names(make):
    with pytest.raises(UnknownTaskError) as exc:
        make("make_soup")
    message = str(exc.value)
    assert "make_soup" in message
    for name in TASK_NAMES:
        assert name in message


def test_step_before_reset_raises_reset_needed():
    env = KitchenEnv("lid_closing")
    with pytest.raises(gym.error.ResetNeeded):
        env.step(C.HOME_ACTION)


PERTURBATIONS = {
    "qvel_huge": lambda d: d.qvel.__setitem__(slice(None), 1e30),
    "qvel_nan": lambda d: d.qvel.__setitem__(0, np.nan),
    "qpos_nan": lambda d: d.qpos.__setitem__(slice(None), np.nan),
    "applied_force_huge": lambda d: d.qfrc_applied.__setitem__(slice(None), 1e30),
}


@pytest.mark.parametrize("perturb", list(PERTURBATIONS))
def test_physics_instability_terminates_the_episode(env, perturb, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to ./MUJOCO_LOG.TXT
    env.reset(seed=4)
    env.step(C.HOME_ACTION)
    PERTURBATIONS[perturb](env.physics.data)
    t = time.perf_counter()
    obs, reward, terminated, truncated, info = env.step(C.HOME_ACTION)
    assert time.perf_counter() - t < 5, "instability handling hung"
    assert terminated is True and truncated is False
    assert info["physics_unstable"] is True
    assert info["is_success"] is False and reward == 0.0
    assert env.observation_space.contains(obs)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(C.HOME_ACTION)
    env.reset(seed=4)  # a reset recovers
    _, _, terminated, _, info = env.step(C.HOME_ACTION)
    assert not terminated and "physics_unstable" not in info
