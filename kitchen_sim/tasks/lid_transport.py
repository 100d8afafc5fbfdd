"""lid_transport: move lid B from the plate into the sink basin."""

from __future__ import annotations

import numpy as np

from kitchen_sim.dimensions import LID
from kitchen_sim.layout import Layout
from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.tasks._lid import LidTask
from kitchen_sim.tasks.geometry import SINK_CENTER, SINK_FLOOR_Z, inside_sink

BELOW_COUNTER = -0.05  # m: the lid's centre must be this far below the counter top


class LidTransport(LidTask):
    name = "lid_transport"
    target = "lid_b"
    prompt = "move the lid from the plate into the sink"

    def goal_position(self, physics: KitchenPhysics, layout: Layout) -> np.ndarray:
        return np.array([*SINK_CENTER, SINK_FLOOR_Z + LID["half_thick"]])

    def placed(self, physics: KitchenPhysics, layout: Layout) -> bool:
        p = physics.pos(self.target)
        return inside_sink(p, margin=0.03) and p[2] < BELOW_COUNTER
