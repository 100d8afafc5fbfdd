"""The kitchen through DeepMind's `dm_env` interface: a thin adapter over `KitchenEnv`.

    from kitchen_sim.dm_env_adapter import KitchenDmEnv
    env = KitchenDmEnv("lid_opening", seed=0)
    timestep = env.reset()                      # dm_env.StepType.FIRST
    while not timestep.last():
        timestep = env.step(my_policy(timestep.observation))

Needs the optional extra `pip install -e ".[dm_env]"`. The observation is the Gymnasium env's,
`{"pixels": {"top", "side", "hand"}: uint8 HWC, "agent_pos": float32 (5,)}` (`agent_pos` is for
experts and logging, never a policy input), the action its 5 absolute joint targets, the reward
1.0 on a step where the task is accomplished. `dm_env` has no seed in `reset`: episode k of an
adapter made with `seed=S` is the Gymnasium env's `reset(seed=S + k)`, so a run of episodes is
reproducible; `seed=None` draws fresh layouts. The 60th step ends the episode as a truncation
(discount 1.0), an unstable physics step as a termination (discount 0.0).
"""

from __future__ import annotations

import dm_env
import numpy as np
from dm_env import specs

from kitchen_sim import constants as C
from kitchen_sim.env import KitchenEnv


class KitchenDmEnv(dm_env.Environment):
    """One task of the kitchen as a `dm_env.Environment`.

    Args:
        task: task name (`kitchen_sim.TASK_NAMES`).
        seed: the first episode's layout seed (None: fresh layouts from the OS's entropy).
        image_scale: as `KitchenEnv`'s.
    """

    def __init__(self, task: str = "lid_opening", seed: int | None = None, image_scale: float = 1.0):
        self._env = KitchenEnv(task, image_scale=image_scale)
        self._next_seed = seed
        self._reset_next = True

    def reset(self) -> dm_env.TimeStep:
        seed = self._next_seed
        if self._next_seed is not None:
            self._next_seed += 1
        obs, _ = self._env.reset(seed=seed)
        self._reset_next = False
        return dm_env.restart(obs)

    def step(self, action) -> dm_env.TimeStep:
        if self._reset_next:  # dm_env's contract: a step after the last one starts a new episode
            return self.reset()
        obs, reward, terminated, truncated, info = self._env.step(np.asarray(action, dtype=np.float32))
        if terminated:
            self._reset_next = True
            return dm_env.termination(np.float64(reward), obs)
        if truncated:
            self._reset_next = True
            return dm_env.truncation(np.float64(reward), obs)
        return dm_env.transition(np.float64(reward), obs)

    def observation_spec(self) -> dict:
        space = self._env.observation_space
        pixels = {cam: specs.BoundedArray(space["pixels"][cam].shape, np.uint8, 0, 255, name=cam)
                  for cam in C.CAMERAS}
        joints = space["agent_pos"]
        return {"pixels": pixels,
                "agent_pos": specs.BoundedArray(joints.shape, np.float32, joints.low, joints.high, name="agent_pos")}

    def action_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((len(C.ACTION_NAMES),), np.float32, C.ACTION_LOW, C.ACTION_HIGH, name="action")

    def reward_spec(self) -> specs.Array:
        return specs.Array((), np.float64, name="reward")

    def close(self) -> None:
        self._env.close()
