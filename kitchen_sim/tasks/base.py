"""What every task defines: which object moves, where it is grasped, where it must end up."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.layout import Layout
from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.tasks.geometry import inside_sink

STAGES = ("reached", "grasped", "lifted", "placed", "released")
REACH_RADIUS = 0.02  # m: the tool point within this of the grasp point counts as reached
LIFT_HEIGHT = 0.03  # m above its starting height, while grasped, counts as lifted
REST_TIME = 0.5  # s: the object must have been at rest this long (every control step of it)
REST_STEPS = round(REST_TIME / C.CONTROL_PERIOD)
REST_DRIFT = 0.005  # m: and moved less than this over that time (catches motion between samples)
ANCHOR_TOLERANCE = 0.03  # m: a goal that rides on a movable object holds only if it stayed this close


class Task(ABC):
    """One manipulation task on the shared kitchen layout.

    Subclasses set `name`, `target` (the body that moves) and `prompt` (the task in words) and
    define where the tool grasps it, where the object must come to rest, and the `placed`
    predicate. A task whose goal sits on a movable object names it as `anchor` (the pan): that
    goal only counts while the anchor stays within ANCHOR_TOLERANCE of where it started and out
    of the sink. Success is strict (`StageTracker`): the object was lifted, is placed, has been
    at rest for REST_TIME, and touches no geom of the robot, at the step asked.
    """

    name: str
    target: str
    prompt: str  # the task in words, for language-conditioned policies (LeRobot's tasks.parquet)
    anchor: str | None = None  # movable object the goal rides on, if any
    carry_clearance: float = 0.12  # m: height of the object's lowest point while carried (clears the pot)
    release_drop: float = 0.008  # m above its resting height at which the object is let go

    @abstractmethod
    def grasp_point(self, physics: KitchenPhysics) -> np.ndarray:
        """Where the tool point goes to pinch the target, from its true pose."""

    @abstractmethod
    def goal_position(self, physics: KitchenPhysics, layout: Layout) -> np.ndarray:
        """Where the expert aims the target's body origin.

        `placed` decides success, and may accept a region around it (lid_opening aims at a free
        spot inside its goal circle).
        """

    @abstractmethod
    def placed(self, physics: KitchenPhysics, layout: Layout) -> bool:
        """Whether the target lies at its goal now (regardless of the gripper)."""


class StageTracker:
    """Stage flags of one episode, updated once per control step.

    `reached`, `grasped` (both pads on the object), `lifted` (grasped and LIFT_HEIGHT above its
    start) latch; `placed` (at the goal, and the goal's anchor where it started and out of the
    sink) and `released` (no robot geom touches the object) are the current state. Success
    needs `lifted`, `placed` and `released`, and the object at rest at every one of the last
    REST_STEPS + 1 control steps, having drifted less than REST_DRIFT over them.
    """

    def __init__(self, task: Task, physics: KitchenPhysics, layout: Layout):
        self.task, self.physics, self.layout = task, physics, layout
        self.start_height = float(physics.pos(task.target)[2])
        self.anchor_start = physics.pos(task.anchor) if task.anchor else None
        self.latched = {"reached": False, "grasped": False, "lifted": False}
        self._recent: deque[tuple[bool, np.ndarray]] = deque(maxlen=REST_STEPS + 1)

    def update(self) -> tuple[dict[str, bool], bool]:
        """Stages after the latest step, and whether the task is accomplished right now."""
        p, t = self.physics, self.task
        left, right = p.finger_contacts(t.target)
        held = left and right
        if np.linalg.norm(p.tool_pos() - t.grasp_point(p)) < REACH_RADIUS:
            self.latched["reached"] = True
        self.latched["grasped"] |= held
        position = p.pos(t.target)
        if held and position[2] > self.start_height + LIFT_HEIGHT:
            self.latched["lifted"] = True
        placed = bool(t.placed(p, self.layout)) and self.anchor_in_place()
        released = not p.robot_touches(t.target)
        self._recent.append((p.at_rest(t.target), position))
        stages = dict(self.latched, placed=placed, released=released)
        success = self.latched["lifted"] and placed and released and self.rested()
        return stages, bool(success)

    def anchor_in_place(self) -> bool:
        """Whether the goal's anchor (if any) is still where it started, and not in the sink."""
        if self.anchor_start is None:
            return True
        now = self.physics.pos(self.task.anchor)
        return bool(np.linalg.norm(now - self.anchor_start) <= ANCHOR_TOLERANCE and not inside_sink(now, 0.0))

    def rested(self) -> bool:
        """Whether the object was at rest at each of the last REST_STEPS + 1 steps, barely moving.

        Barely: every position of those steps within REST_DRIFT of the first.
        """
        if len(self._recent) <= REST_STEPS:
            return False
        first = self._recent[0][1]
        return all(rest for rest, _ in self._recent) and all(
            np.linalg.norm(pos - first) < REST_DRIFT for _, pos in self._recent)
