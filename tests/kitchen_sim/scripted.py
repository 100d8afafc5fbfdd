"""Scripted control for tests: drive a KitchenEnv with the expert, or with tool-point waypoints."""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim import kinematics
from kitchen_sim.env import KitchenEnv
from kitchen_sim.experts import ScriptedExpert


def tool_action(tool: np.ndarray, gripper: float) -> np.ndarray:
    """The 5-D action: tool point at `tool` (fingers down), gripper at `gripper`."""
    return np.array([*kinematics.inverse_pointing_down(tool), gripper], dtype=np.float32)


class Episode:
    """What a scripted run saw: per-step infos and rewards, and the last step's outputs."""

    def __init__(self):
        self.infos: list[dict] = []
        self.rewards: list[float] = []
        self.terminated = self.truncated = False

    def step(self, env: KitchenEnv, action: np.ndarray) -> dict:
        _, reward, self.terminated, self.truncated, info = env.step(action)
        self.infos.append(info)
        self.rewards.append(reward)
        return info

    @property
    def info(self) -> dict:
        return self.infos[-1]


def expert_for(env: KitchenEnv, task=None) -> ScriptedExpert:
    """A fresh expert on `env`'s current episode; `task` (a modified copy) is what it plans for."""
    return ScriptedExpert(task if task is not None else env.task, env.physics, env.layout)


def task_copy(env: KitchenEnv, **attrs):
    """A shallow copy of the env's task with attributes replaced (the env's own is untouched)."""
    t = copy.copy(env.task)
    for k, v in attrs.items():
        setattr(t, k, v)
    return t


def run_expert(env: KitchenEnv, expert: ScriptedExpert, ep: Episode | None = None,
               stop: Callable[[ScriptedExpert, int], bool] | None = None,
               steps: int = C.EPISODE_STEPS) -> Episode:
    """Step the expert until `steps` steps in all, or until `stop(expert, step)` (checked after
    the expert chose its action and before it is sent)."""
    ep = ep or Episode()
    while len(ep.infos) < steps:
        action = expert.act()
        if stop is not None and stop(expert, len(ep.infos)):
            break
        ep.step(env, action)
        expert.observe()
        if ep.terminated or ep.truncated:
            break
    return ep


def pick(env: KitchenEnv, seed: int, max_steps: int = 40) -> tuple[ScriptedExpert, Episode]:
    """Reset; run the expert's pick phases until it has checked its grasp and planned the lift."""
    env.reset(seed=seed)
    expert = expert_for(env)
    ep = Episode()
    while len(ep.infos) < max_steps:
        if expert.queue and expert.queue[0].name == "lift" and expert._segment is None:
            return expert, ep
        ep.step(env, expert.act())
        expert.observe()
    raise AssertionError(f"the expert did not grasp {env.task.target} in {max_steps} steps "
                         f"(phase {expert.phase})")


def move_tool(env: KitchenEnv, ep: Episode, start: np.ndarray, end: np.ndarray, gripper: float,
              steps: int) -> np.ndarray:
    """Move the tool point linearly from `start` to `end` over `steps` control steps."""
    for k in range(1, steps + 1):
        ep.step(env, tool_action(start + (end - start) * k / steps, gripper))
    return np.asarray(end, dtype=float)
