"""lid_closing: move lid B from the plate onto the frying pan, centred, lying on its rim."""

from __future__ import annotations

import numpy as np

from kitchen_sim.dimensions import LID
from kitchen_sim.layout import Layout
from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.tasks._lid import LidTask, lid_flat
from kitchen_sim.tasks.geometry import PAN_RIM_Z, planar_distance

CENTRE_TOLERANCE = 0.015  # m between the lid's and the pan's centres
HEIGHT_TOLERANCE = 0.006  # m around resting on the rim


class LidClosing(LidTask):
    name = "lid_closing"
    target = "lid_b"
    prompt = "move the lid from the plate onto the frying pan"
    anchor = "pan"  # the goal follows the pan: it must stay where it started

    def goal_position(self, physics: KitchenPhysics, layout: Layout) -> np.ndarray:
        pan = physics.pos("pan")
        return np.array([pan[0], pan[1], pan[2] + PAN_RIM_Z + LID["half_thick"]])

    def placed(self, physics: KitchenPhysics, layout: Layout) -> bool:
        p, goal = physics.pos(self.target), self.goal_position(physics, layout)
        return (planar_distance(p, goal) < CENTRE_TOLERANCE and abs(p[2] - goal[2]) < HEIGHT_TOLERANCE
                and lid_flat(physics, self.target))
