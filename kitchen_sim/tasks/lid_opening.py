"""lid_opening: take lid A off the pot and put it on the counter in front of the pot."""

from __future__ import annotations

import numpy as np

from kitchen_sim.dimensions import BALL, LID, POT
from kitchen_sim.layout import Layout
from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.tasks._lid import LidTask, lid_flat
from kitchen_sim.tasks.geometry import LID_REST_Z, planar_distance

GOAL_RADIUS = 0.06  # m: the lid's centre within this of the goal spot
ON_COUNTER_TOLERANCE = 0.004  # m above its flat-on-counter height
CLEARANCE = 0.012  # m of counter left between the set-down lid and its neighbours
REACH_LIMIT = 0.43  # m from the waist axis: beyond it the arm nears full stretch and slows down
MAX_SHIFT = 0.04  # m: the set-down spot stays within this of the goal's centre (2 cm inside its circle)


class LidOpening(LidTask):
    name = "lid_opening"
    target = "lid_a"
    prompt = "open the lid of the pot"

    def goal_position(self, physics: KitchenPhysics, layout: Layout) -> np.ndarray:
        """Where the expert sets the lid down: a free spot near the goal's centre.

        The goal's centre, pulled in to REACH_LIMIT from the waist axis, then pushed clear of the
        pot, lid B and the ball (clearance wins over reach), as far as MAX_SHIFT allows. `placed`
        still judges against the goal circle itself.

        The goal's centre lies 0.1389 m from the pot's, a hair under the 0.139 m that clearance
        asks, so the pot's push (under 0.1 mm) acts in nearly every episode.
        """
        goal = np.asarray(layout.lid_opening_goal)
        neighbours = [(physics.pos("pot")[:2], POT["radius"]), (physics.pos("lid_b")[:2], LID["radius"]),
                      (physics.pos("ball")[:2], BALL["radius"])]
        spot = goal.copy()
        for _ in range(20):  # reach, then clearance: a slow reach costs time, an overlap the task
            spot = spot * min(1.0, REACH_LIMIT / np.linalg.norm(spot))
            for centre, radius in neighbours:
                away = spot - centre
                gap = LID["radius"] + radius + CLEARANCE - np.linalg.norm(away)
                if gap > 0:
                    spot = spot + away / np.linalg.norm(away) * gap
            shift = spot - goal
            spot = goal + shift * min(1.0, MAX_SHIFT / max(np.linalg.norm(shift), 1e-9))
        return np.array([*spot, LID_REST_Z])

    def placed(self, physics: KitchenPhysics, layout: Layout) -> bool:
        p = physics.pos(self.target)
        return (planar_distance(p, layout.lid_opening_goal) < GOAL_RADIUS
                and p[2] < LID_REST_Z + ON_COUNTER_TOLERANCE and lid_flat(physics, self.target))
