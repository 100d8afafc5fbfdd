"""pan_transport: carry the frying pan by its handle into the sink basin."""

from __future__ import annotations

import numpy as np

from kitchen_sim.layout import Layout
from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.tasks.base import Task
from kitchen_sim.tasks.geometry import SINK_CENTER, SINK_FLOOR_Z, inside_sink

GOAL_OFFSET_Y = -0.045  # m: the pan's centre sits toward the sink's far end, leaving room for the handle
BELOW_COUNTER = -0.06  # m: the pan's origin (its base) this far below the counter top
UPRIGHT_TILT = 0.35  # rad


class PanTransport(Task):
    name = "pan_transport"
    target = "pan"
    prompt = "put the frying pan into the sink"

    def grasp_point(self, physics: KitchenPhysics) -> np.ndarray:
        return physics.pos("pan_handle_grip")

    def goal_position(self, physics: KitchenPhysics, layout: Layout) -> np.ndarray:
        return np.array([SINK_CENTER[0], SINK_CENTER[1] + GOAL_OFFSET_Y, SINK_FLOOR_Z])

    def placed(self, physics: KitchenPhysics, layout: Layout) -> bool:
        p = physics.pos(self.target)
        return (inside_sink(p, margin=0.05) and p[2] < BELOW_COUNTER
                and physics.tilt(self.target) < UPRIGHT_TILT)
