"""Fixtures shared by the kitchen_sim tests: one env per task, reused across the session."""

from __future__ import annotations

import pytest

import kitchen_sim  # noqa: F401  (selects MUJOCO_GL before any test module imports mujoco)
from kitchen_sim.recording import get_env


@pytest.fixture(scope="session")
def task_env():
    """`task_env(task)`: the process's shared KitchenEnv for `task` (the one record_episode uses).

    Tests that change the env (pixel filters, task attributes) must undo it."""
    return get_env
