"""The kitchen through `dm_env`: DeepMind's own conformance tests, and the same episode as Gymnasium's."""

from __future__ import annotations

import unittest

import numpy as np
from dm_env import test_utils  # the dev extra installs it: pip install -e ".[dm_env]"

import kitchen_sim  # noqa: F401  (before mujoco)
from kitchen_sim import constants as C
from kitchen_sim.dm_env_adapter import KitchenDmEnv
from kitchen_sim.env import KitchenEnv


class TestKitchenDmEnvConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """`dm_env.test_utils.EnvironmentTestMixin` on one task: DeepMind's own checks of the API
    (step types, specs, the first step after a last one), with actions within the spec."""

    def make_object_under_test(self):
        return KitchenDmEnv("ball_transport", seed=0)

    def make_action_sequence(self):  # one episode and the step that starts the next
        for _ in range(C.EPISODE_STEPS + 1):
            yield C.HOME_ACTION.copy()


def test_an_episode_is_the_gymnasium_envs_episode_with_the_same_seed():
    dm, gym_env = KitchenDmEnv("lid_opening", seed=1000), KitchenEnv("lid_opening")
    first = dm.reset()
    obs, _ = gym_env.reset(seed=1000)
    assert first.first() and first.reward is None
    np.testing.assert_array_equal(first.observation["pixels"]["top"], obs["pixels"]["top"])
    steps = 0
    timestep = first
    while not timestep.last():
        timestep = dm.step(C.HOME_ACTION)
        obs, reward, _, truncated, _ = gym_env.step(C.HOME_ACTION)
        steps += 1
        assert timestep.reward == reward
        np.testing.assert_array_equal(timestep.observation["agent_pos"], obs["agent_pos"])
    assert steps == C.EPISODE_STEPS and truncated and timestep.discount == 1.0  # a truncation
    assert dm.step(C.HOME_ACTION).first()  # the next step starts episode 2, seed 1001
    second, _ = gym_env.reset(seed=1001)
    np.testing.assert_array_equal(dm._env.physics.data.qpos, gym_env.physics.data.qpos)
    assert dm.action_spec().shape == (5,) and dm.observation_spec()["pixels"]["side"].shape == (48, 64, 3)
    dm.close()
    gym_env.close()
