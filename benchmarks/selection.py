"""Closed-loop checkpoint selection during training, on seeds that are neither demo nor
evaluation seeds (2,000,000 and up), so no model is ever selected on its test episodes.
Task k's block starts at 2,000,000 + 10,000 k: its selection seeds are the first 1,000, its
tuning seeds (`tuning_seeds`, for comparing hyperparameters) the 9,000 after them."""

from __future__ import annotations

from collections.abc import Callable

from kitchen_sim import constants as C

SELECTION_SEED_START = 2_000_000
TASK_STRIDE = 10_000  # each task's block: selection seeds first, then its tuning seeds
TUNING_SEED_OFFSET = 1_000  # where a block's tuning seeds start


def _block_start(task: str) -> int:
    return SELECTION_SEED_START + C.TASK_NAMES.index(task) * TASK_STRIDE


def selection_seeds(task: str, n: int) -> list[int]:
    if n > TUNING_SEED_OFFSET:
        raise ValueError(f"at most {TUNING_SEED_OFFSET} selection rollouts per task, got {n}")
    return list(range(_block_start(task), _block_start(task) + n))


def tuning_seeds(task: str, n: int) -> list[int]:
    """Seeds on which hyperparameter choices are compared: never evaluation, demo or selection."""
    if n > TASK_STRIDE - TUNING_SEED_OFFSET:
        raise ValueError(f"at most {TASK_STRIDE - TUNING_SEED_OFFSET} tuning rollouts per task, got {n}")
    start = _block_start(task) + TUNING_SEED_OFFSET
    return list(range(start, start + n))


class _InMemoryAgent:
    """Wraps a policy object being trained (no checkpoint round trip)."""

    def __init__(self, policy):
        self.policy = policy

    def begin(self, env):
        self.task_index = env.task_index
        self.policy.reset()

    def act(self, obs):
        return self.policy.act(obs["pixels"], self.task_index)

    def after_step(self):
        pass

    def telemetry(self):
        return {}


def make_eval_fn(rollouts_per_task: int, tasks=C.TASK_NAMES) -> Callable[[object], float]:
    """An `eval_fn(policy) -> success rate` for `mgu_policy.train.train`."""
    from benchmarks.rollout import run_rollout

    def eval_fn(policy) -> float:
        agent = _InMemoryAgent(policy)
        outcomes = [run_rollout(agent, task, seed)["success"]
                    for task in tasks for seed in selection_seeds(task, rollouts_per_task)]
        return sum(outcomes) / len(outcomes)

    return eval_fn
