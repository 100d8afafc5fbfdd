"""Closed-loop checkpoint selection during training, on the selection seeds of `kitchen_sim.seeds`.

Those are neither demo, evaluation nor tuning seeds, so no model is ever selected on its test
episodes.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from benchmarks.protocol.agents import kitchen_image_scale
from kitchen_sim import constants as C
from kitchen_sim.env import EnvPool
from kitchen_sim.seeds import SELECTION


class _InMemoryAgent:
    """Wraps a policy object being trained (no checkpoint round trip)."""

    def __init__(self, policy):
        self.policy = policy
        self.image_scale = kitchen_image_scale(Path("the policy being trained"), policy.config.image_shapes)

    def begin(self, env):
        self.task_index = env.task_index
        self.policy.reset()

    def act(self, obs):
        return self.policy.act(obs["pixels"], self.task_index)

    def after_step(self):
        pass

    def telemetry(self):
        return {}


def make_eval_fn(rollouts_per_task: int, tasks=C.TASK_NAMES, protocol: int = 1) -> Callable[[object], float]:
    """An `eval_fn(policy) -> success rate` for `mgu_policy.training.loop.train`.

    It keeps one env per task (`EnvPool`) for all of its calls.

    Args:
        rollouts_per_task: rollouts per task and call, on the task's first selection seeds.
        protocol: the layouts the episodes are drawn from (the training data's).
    """
    from benchmarks.protocol.rollout import run_rollout

    envs = EnvPool()

    def eval_fn(policy) -> float:
        agent = _InMemoryAgent(policy)
        outcomes = [run_rollout(agent, envs.get(task, agent.image_scale, protocol), seed)["success"]
                    for task in tasks for seed in SELECTION.seeds(task, rollouts_per_task)]
        return sum(outcomes) / len(outcomes)

    return eval_fn
