"""Fixtures shared by the kitchen_sim tests: one env per task, reused across the session."""

from __future__ import annotations

import pytest

import kitchen_sim  # noqa: F401  (selects MUJOCO_GL before any test module imports mujoco)
from kitchen_sim import EnvPool


@pytest.fixture(scope="session")
def env_pool():
    """The session's envs, one per task (pass it to `record_episode` to reuse them)."""
    with EnvPool() as pool:
        yield pool


@pytest.fixture(scope="session")
def task_env(env_pool):
    """`task_env(task)`: the session's shared KitchenEnv for `task`.

    Tests that change the env (task attributes) must undo it."""
    return env_pool.get
