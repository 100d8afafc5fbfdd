"""Missed-grasp demonstrations: the executed arm closes beside the object, the expert re-grasps.

The expert never misses a grasp, so recovery demonstrations (`kitchen_sim.recording`) show drift
corrected but never what follows a miss: a policy that closes beside the ball carries on to the
goal empty-handed. With a miss rate P, a fraction P of a dataset's episodes (drawn per seed) have
their first grasp pushed off target: from the first `descend` the executed tool point is moved
sideways by a horizontal offset (2.5 to 4 cm, any direction), ramped in over a few steps and held
through the close and the expert's `reopen`, then ramped out over the first steps of the next
waypoint (the re-approach, or the lift where the offset grasp held after all). As with the noise, only the
executed command moves: the label stays the expert's clean command, so the episode shows the arm
off the object, the gripper closing beside it, and the expert's re-grasp from there.
"""

from __future__ import annotations

import math

import numpy as np

MISS_STREAM = 17  # the generator of an episode's miss: default_rng([seed, MISS_STREAM])
MIN_OFFSET, MAX_OFFSET = 0.025, 0.040  # m: the sideways offset of the missed grasp's tool point
RAMP_STEPS = 3  # control steps over which the offset comes in and goes out
MAX_MISS_RATE = 1.0


def miss_offset(seed: int, rate: float) -> np.ndarray | None:
    """The (3,) tool-point offset of `seed`'s missed grasp (z = 0), or None if it has none.

    A pure function of (seed, rate): episode `seed` misses when its draw falls below `rate`.
    """
    if not 0.0 <= rate <= MAX_MISS_RATE:
        raise ValueError(f"grasp miss rate must be in [0, {MAX_MISS_RATE:g}], got {rate}")
    if rate == 0.0:
        return None
    rng = np.random.default_rng([seed, MISS_STREAM])
    hit, angle, size = rng.random(), rng.uniform(0.0, 2 * math.pi), rng.uniform(MIN_OFFSET, MAX_OFFSET)
    if hit >= rate:
        return None
    return np.array([size * math.cos(angle), size * math.sin(angle), 0.0])


class MissSchedule:
    """How much of the offset applies at each control step, from the expert's phase at that step.

    Call `weight(phase)` once per step, in order: 0 before the first `descend`, rising to 1 over
    RAMP_STEPS from it, 1 through the first `close` and a following `reopen`, then falling to 0
    over RAMP_STEPS of whatever waypoint comes next, and 0 from then on.
    """

    def __init__(self) -> None:
        self.stage = "before"  # before -> in (ramp in, hold) -> out (ramp out) -> done
        self.k = 0

    def weight(self, phase: str) -> float:
        if self.stage == "before" and phase == "descend":
            self.stage, self.k = "in", 0
        elif self.stage == "in" and phase not in ("descend", "close", "reopen"):
            self.stage, self.k = "out", 0
        if self.stage == "in":
            self.k += 1
            return min(1.0, self.k / RAMP_STEPS)
        if self.stage == "out":
            self.k += 1
            if self.k >= RAMP_STEPS:
                self.stage = "done"
            return max(0.0, 1.0 - self.k / RAMP_STEPS)
        return 0.0
