"""lid_opening: take lid A off the pot and put it on the counter in front of the pot."""

from __future__ import annotations

import numpy as np

from kitchen_sim.layout import Layout
from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.tasks._lid import LidTask, lid_flat
from kitchen_sim.tasks.geometry import LID_REST_Z, planar_distance

GOAL_RADIUS = 0.06  # m: the lid's centre within this of the goal spot
ON_COUNTER_TOLERANCE = 0.004  # m above its flat-on-counter height


class LidOpening(LidTask):
    name = "lid_opening"
    target = "lid_a"

    def goal_position(self, physics: KitchenPhysics, layout: Layout) -> np.ndarray:
        return np.array([*layout.lid_opening_goal, LID_REST_Z])

    def placed(self, physics: KitchenPhysics, layout: Layout) -> bool:
        p = physics.pos(self.target)
        return (planar_distance(p, layout.lid_opening_goal) < GOAL_RADIUS
                and p[2] < LID_REST_Z + ON_COUNTER_TOLERANCE and lid_flat(physics, self.target))
