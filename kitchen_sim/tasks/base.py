"""What every task defines: which object moves, where it is grasped, where it must end up."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from kitchen_sim.layout import Layout
from kitchen_sim.physics import KitchenPhysics

STAGES = ("reached", "grasped", "lifted", "placed", "released")
REACH_RADIUS = 0.02  # m: the tool point within this of the grasp point counts as reached
LIFT_HEIGHT = 0.03  # m above its starting height, while grasped, counts as lifted


class Task(ABC):
    """One manipulation task on the shared kitchen layout.

    Subclasses set `name` and `target` (the body that moves) and define where the tool grasps
    it, where the object must come to rest, and the `placed` predicate. Success is strict: the
    object was lifted, is placed, at rest, and released by both fingers, at the step asked.
    """

    name: str
    target: str
    carry_clearance: float = 0.12  # m: height of the object's lowest point while carried (clears the pot)
    release_drop: float = 0.008  # m above its resting height at which the object is let go

    @abstractmethod
    def grasp_point(self, physics: KitchenPhysics) -> np.ndarray:
        """Where the tool point goes to pinch the target, from its true pose."""

    @abstractmethod
    def goal_position(self, physics: KitchenPhysics, layout: Layout) -> np.ndarray:
        """Where the expert aims the target's body origin; `placed` decides success, and may
        accept a region around it (lid_opening aims at a free spot inside its goal circle)."""

    @abstractmethod
    def placed(self, physics: KitchenPhysics, layout: Layout) -> bool:
        """Whether the target lies at its goal now (regardless of the gripper)."""


class StageTracker:
    """Stage flags of one episode: reached/grasped/lifted latch; placed/released are current."""

    def __init__(self, task: Task, physics: KitchenPhysics, layout: Layout):
        self.task, self.physics, self.layout = task, physics, layout
        self.start_height = float(physics.pos(task.target)[2])
        self.latched = {"reached": False, "grasped": False, "lifted": False}

    def update(self) -> tuple[dict[str, bool], bool]:
        """Stages after the latest step, and whether the task is accomplished right now."""
        p, t = self.physics, self.task
        left, right = p.finger_contacts(t.target)
        held = left and right
        if np.linalg.norm(p.tool_pos() - t.grasp_point(p)) < REACH_RADIUS:
            self.latched["reached"] = True
        self.latched["grasped"] |= held
        if held and p.pos(t.target)[2] > self.start_height + LIFT_HEIGHT:
            self.latched["lifted"] = True
        placed = bool(t.placed(p, self.layout))
        released = not (left or right)
        stages = dict(self.latched, placed=placed, released=released)
        success = self.latched["lifted"] and placed and released and p.at_rest(t.target)
        return stages, bool(success)
