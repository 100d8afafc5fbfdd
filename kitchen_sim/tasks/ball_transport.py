"""ball_transport: pick up the ball and put it into the frying pan."""

from __future__ import annotations

import numpy as np

from kitchen_sim.dimensions import BALL, PAN
from kitchen_sim.layout import Layout
from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.tasks.base import Task
from kitchen_sim.tasks.geometry import planar_distance


class BallTransport(Task):
    name = "ball_transport"
    target = "ball"
    prompt = "put the ball into the frying pan"
    anchor = "pan"  # the goal follows the pan: it must stay where it started
    release_drop = 0.01
    carry_clearance = 0.08

    def grasp_point(self, physics: KitchenPhysics) -> np.ndarray:
        return physics.pos("ball")

    def goal_position(self, physics: KitchenPhysics, layout: Layout) -> np.ndarray:
        pan = physics.pos("pan")
        return np.array([pan[0], pan[1], pan[2] + PAN["base"] + BALL["radius"]])

    def placed(self, physics: KitchenPhysics, layout: Layout) -> bool:
        ball, pan = physics.pos("ball"), physics.pos("pan")
        inner = PAN["radius"] - PAN["wall"]
        return (planar_distance(ball, pan) < inner - BALL["radius"] * 0.5
                and ball[2] < pan[2] + PAN["height"])
