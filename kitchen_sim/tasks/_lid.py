"""Shared pieces of the three lid tasks: the knob grasp and the flat rest test."""

from __future__ import annotations

import numpy as np

from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.tasks.base import Task
from kitchen_sim.tasks.geometry import KNOB_GRASP_BELOW_TOP, KNOB_TOP

FLAT_TILT = 0.15  # rad: a lid tilted less than this lies flat


def knob_grasp_point(physics: KitchenPhysics, lid: str) -> np.ndarray:
    """Tool point between the pads, just below the top of the lid's knob."""
    origin = physics.pos(lid)
    return origin + np.array([0.0, 0.0, KNOB_TOP - KNOB_GRASP_BELOW_TOP])


def lid_flat(physics: KitchenPhysics, lid: str) -> bool:
    return physics.tilt(lid) < FLAT_TILT


class LidTask(Task):
    """A task that carries a lid by its knob."""

    def grasp_point(self, physics: KitchenPhysics) -> np.ndarray:
        return knob_grasp_point(physics, self.target)
