"""Privileged layout targets: where every object is at each step, read from the stored simulator state.

For auxiliary losses and perception probes only (training time, never a policy input). The 14
numbers per step, in :data:`LAYOUT_NAMES` order: the world (x, y) in metres of the pot, lid A,
the pan, the plate, lid B and the ball (their free joints' positions), then the cosine and sine
of the pan's yaw. Every goal of the five tasks is fixed or rides on one of these objects (the
sink is fixed; lid_opening's spot is the pot's plus a constant offset).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import h5py
import numpy as np

from kitchen_sim.scene import SceneIndex, load_model

OBJECTS = ("pot", "lid_a", "pan", "plate", "lid_b", "ball")
LAYOUT_NAMES = tuple(f"{o}_{axis}" for o in OBJECTS for axis in ("x", "y")) + ("pan_yaw_cos", "pan_yaw_sin")
LAYOUT_DIM = len(LAYOUT_NAMES)
# Which target columns are each task's own object (what its grasp must aim at).
TASK_OBJECT = {"lid_opening": "lid_a", "pan_transport": "pan", "ball_transport": "ball",
               "lid_closing": "lid_b", "lid_transport": "lid_b"}
# The object each task's goal rides on, where it moves with the layout (lid_opening's spot is the
# pot's plus a constant offset; the sink of the other two is fixed).
TASK_GOAL = {"lid_opening": "pot", "ball_transport": "pan", "lid_closing": "pan"}


@functools.lru_cache(maxsize=1)
def _free_qpos() -> dict[str, int]:
    return SceneIndex.build(load_model()).free_qpos


def layout_from_qpos(qpos: np.ndarray) -> np.ndarray:
    """``(T, nq)`` simulator positions -> ``(T, 14)`` layout targets (float32).

    Raises:
        ValueError: ``qpos`` is not 2-D with the scene's number of positions.
    """
    qpos = np.asarray(qpos)
    addresses = _free_qpos()
    needed = max(addresses.values()) + 7
    if qpos.ndim != 2 or qpos.shape[1] < needed:
        raise ValueError(f"qpos must be (T, nq) with nq >= {needed} (the kitchen scene's), "
                         f"got {qpos.shape}")
    columns = []
    for name in OBJECTS:
        a = addresses[name]
        columns += [qpos[:, a], qpos[:, a + 1]]
    a = addresses["pan"]
    w, x, y, z = (qpos[:, a + 3 + i] for i in range(4))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    columns += [np.cos(yaw), np.sin(yaw)]
    return np.stack(columns, axis=1).astype(np.float32)


def episode_layout_targets(path: str | os.PathLike) -> np.ndarray:
    """The layout targets ``(T, 14)`` of one episode file (its ``/sim/qpos``).

    Raises:
        ValueError: the file has no ``/sim/qpos`` (not an episode written by `mgu demos`).
    """
    with h5py.File(Path(path), "r") as f:
        if "sim/qpos" not in f:
            raise ValueError(f"{path} has no /sim/qpos, so no layout targets; record it with `mgu demos`")
        qpos = f["sim/qpos"][()]
    return layout_from_qpos(qpos)


def task_own_columns() -> dict[str, tuple[int, ...]]:
    """Each task's own target columns: its object's (x, y) (:data:`TASK_OBJECT`), the moving goal's
    (x, y) where the task has one (:data:`TASK_GOAL`), and the pan's yaw for ``pan_transport``,
    whose grasp is on the handle (a config's ``layout_columns``)."""
    own = {}
    for task, obj in TASK_OBJECT.items():
        names = [f"{obj}_x", f"{obj}_y"]
        if task in TASK_GOAL:
            names += [f"{TASK_GOAL[task]}_x", f"{TASK_GOAL[task]}_y"]
        if obj == "pan":
            names += ["pan_yaw_cos", "pan_yaw_sin"]
        own[task] = tuple(LAYOUT_NAMES.index(n) for n in names)
    return own
