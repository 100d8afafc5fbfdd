"""The shared starting layout of all five tasks, randomised per episode.

Every object starts at its nominal spot (the MJCF's placement) shifted by a uniform offset in
x and y and turned by a uniform yaw. The lids ride on the pot and on the plate. The ranges are
wide enough (a 5 cm square per object) that a policy must look at the scene to succeed.
Demonstrations may be recorded on wider layouts (`spread` > 1, `mgu demos --layout-spread`);
the benchmark's episodes always use spread 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kitchen_sim.dimensions import BALL, PAN, PLATE, POT

NOMINAL = {name: spec["pos"] for name, spec in  # (x, y) in the robot base frame, metres
           {"pot": POT, "pan": PAN, "plate": PLATE, "ball": BALL}.items()}
POSITION_RANGE = 0.025  # +- metres, per object and axis
PAN_YAW_RANGE = 0.15  # +- rad about the handle pointing at the robot
LID_ON_RANGE = 0.004  # +- metres, lid offset on its pot or plate
MAX_LAYOUT_SPREAD = 2.0  # at most twice POSITION_RANGE: beyond it neighbouring props can overlap

# Goal spot of lid_opening, relative to the pot: in front of it on the counter.
LID_OPENING_GOAL_OFFSET = (0.12, -0.07)


@dataclass(frozen=True)
class Layout:
    """Sampled (x, y) of each object and the pan's yaw; lids given as offsets on their base."""

    pot: tuple[float, float]
    pan: tuple[float, float]
    pan_yaw: float
    plate: tuple[float, float]
    ball: tuple[float, float]
    lid_a_offset: tuple[float, float]
    lid_b_offset: tuple[float, float]
    yaws: dict[str, float]  # cosmetic yaws of the round objects
    lid_goal_offset: tuple[float, float] = LID_OPENING_GOAL_OFFSET  # lid_opening's goal, from the pot

    @property
    def lid_opening_goal(self) -> tuple[float, float]:
        """The (x, y) goal spot of lid_opening: `lid_goal_offset` from the pot (protocol 1: always
        LID_OPENING_GOAL_OFFSET; protocol 2 picks one that fits the layout)."""
        return (self.pot[0] + self.lid_goal_offset[0], self.pot[1] + self.lid_goal_offset[1])


def sample_layout(rng: np.random.Generator, spread: float = 1.0) -> Layout:
    """Draw a layout from `rng` (the env's `np_random`).

    Args:
        spread: the objects' position range in units of POSITION_RANGE (0 to MAX_LAYOUT_SPREAD);
            1, the benchmark's, draws exactly the layouts it always drew. Yaws and the lids'
            offsets on their bases do not scale.
    """
    if not 0 <= spread <= MAX_LAYOUT_SPREAD:  # also refuses nan
        raise ValueError(f"layout spread must be from 0 to {MAX_LAYOUT_SPREAD:g}, got {spread}")
    half = POSITION_RANGE * (float(spread) + 0.0)  # + 0.0: -0.0 becomes 0.0, an empty range numpy accepts

    def jitter(name: str) -> tuple[float, float]:
        x, y = NOMINAL[name]
        dx, dy = rng.uniform(-half, half, size=2)
        return (x + float(dx), y + float(dy))

    pot, pan, plate, ball = (jitter(n) for n in ("pot", "pan", "plate", "ball"))
    pan_yaw = math.atan2(pan[1], pan[0]) + float(rng.uniform(-PAN_YAW_RANGE, PAN_YAW_RANGE))
    lid_a = tuple(float(v) for v in rng.uniform(-LID_ON_RANGE, LID_ON_RANGE, size=2))
    lid_b = tuple(float(v) for v in rng.uniform(-LID_ON_RANGE, LID_ON_RANGE, size=2))
    yaws = {n: float(rng.uniform(-math.pi, math.pi)) for n in ("pot", "plate", "lid_a", "lid_b", "ball")}
    return Layout(pot, pan, pan_yaw, plate, ball, lid_a, lid_b, yaws)
