"""The kitchen simulator: a wx250s arm, a toy kitchen, three cameras, five tasks (no torch here).

Importing this package chooses the headless GL backend (EGL, then OSMesa) and registers one
Gymnasium id per task, e.g. `gymnasium.make("KitchenSim/LidOpening-v0")`.
"""

from kitchen_sim import render  # noqa: F401, I001  (must precede any mujoco import)

import gymnasium as gym

from kitchen_sim import constants
from kitchen_sim.env import EnvPool, KitchenEnv, tile_views
from kitchen_sim.experts import ScriptedExpert
from kitchen_sim.tasks import TASK_NAMES, gym_id, make_task

for _name in TASK_NAMES:
    if gym_id(_name) not in gym.registry:
        gym.register(gym_id(_name), entry_point="kitchen_sim.env:KitchenEnv",
                     max_episode_steps=constants.EPISODE_STEPS, kwargs={"task": _name})

__all__ = ["EnvPool", "KitchenEnv", "ScriptedExpert", "TASK_NAMES", "constants", "gym_id",
           "make_task", "tile_views"]
