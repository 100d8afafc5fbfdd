"""Scripted experts: a storyboard of named waypoints, executed through the policy's action space.

The expert reads the true object poses (it is privileged), plans the tool point through named
waypoints, and turns each interpolated point into the 5-D joint-target action by closed-form
inverse kinematics, with the gripper pointing down. It checks the grasp where contact matters:
if the pads do not both touch the object after closing, or the object slips out on the way, it
opens, backs off and re-approaches from the object's new pose (at most MAX_REGRASPS times, then
it gives up and lifts away, open).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim import kinematics
from kitchen_sim.layout import Layout
from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.tasks.base import Task

TOOL_SPEED = 0.035  # m per control step (0.35 m/s) on long moves
HOVER = 0.06  # m above the grasp point, at least, before descending
TRAVEL_Z = 0.14  # m: empty-handed moves cross the kitchen at this tool height (above every knob)
RETREAT = 0.06  # m straight up after releasing
MAX_REGRASPS = 2
MAX_JOINT_STEP = 0.3  # rad per control step (3 rad/s), under the servos' pi rad/s limit
MIN_JERK_PEAK = 1.875  # peak / mean speed of a min-jerk profile
GRIP_SQUEEZE = C.GRIPPER_CLOSED  # command the closed limit; the pads stop on the object


@dataclass
class Waypoint:
    """Move the tool point to `tool` over `steps` control steps with the gripper at `gripper`."""

    name: str
    tool: np.ndarray
    gripper: float
    steps: int


def _steps_for(a: np.ndarray, b: np.ndarray, minimum: int) -> int:
    return max(minimum, math.ceil(float(np.linalg.norm(b - a)) / TOOL_SPEED))


def _min_jerk(s: float) -> float:
    return s * s * s * (10 - 15 * s + 6 * s * s)


class ScriptedExpert:
    """Pick-and-place expert for any `Task`: `act()` before each env step, `observe()` after it."""

    def __init__(self, task: Task, physics: KitchenPhysics, layout: Layout):
        self.task, self.physics, self.layout = task, physics, layout
        self.tool = physics.tool_pos()
        self.gripper = float(physics.arm_state()[4])
        self.regrasps = 0
        self.phase = "start"
        self.command_tool = self.tool.copy()  # the tool point of the last action `act()` returned
        self.queue: deque[Waypoint] = deque()
        self._segment: tuple[np.ndarray, float, Waypoint, int] | None = None
        self._pending_check: str | None = None
        self._plan_pick()

    # ------------------------------------------------------------------ storyboards
    def _plan_pick(self) -> None:
        grasp = self.task.grasp_point(self.physics)
        travel_z = max(TRAVEL_Z, grasp[2] + HOVER)
        up = np.array([*self.tool[:2], travel_z])
        above = np.array([*grasp[:2], travel_z])
        self._push(
            Waypoint("rise", up, C.GRIPPER_OPEN, 3 if up[2] > self.tool[2] + 0.01 else 0),
            Waypoint("above_object", above, C.GRIPPER_OPEN, _steps_for(up, above, 5)),
            Waypoint("descend", grasp, C.GRIPPER_OPEN, _steps_for(above, grasp, 6)),
            Waypoint("close", grasp, GRIP_SQUEEZE, 3),
        )

    def _plan_place(self) -> None:
        """Plan lift, carry, lower, settle, release and retreat from the grasp as held now."""
        p, task = self.physics, self.task
        tool = self.tool
        obj = p.pos(task.target)
        offset = obj - p.tool_pos()  # object origin relative to the tool, at the current waist angle
        bottom = self._lowest_point() - p.tool_pos()[2]
        goal = task.goal_position(p, self.layout)
        carry_z = max(task.carry_clearance, self._lowest_point() + 0.04) - bottom
        lift = np.array([*tool[:2], carry_z])
        release_z = goal[2] + task.release_drop - offset[2]
        grasp_angle = math.atan2(tool[1], tool[0])
        above_goal = np.array([*self._tool_xy_for(goal, offset, grasp_angle), carry_z])
        release = np.array([*above_goal[:2], release_z])
        retreat = release + [0, 0, RETREAT]
        self._push(
            Waypoint("lift", lift, GRIP_SQUEEZE, _steps_for(tool, lift, 5)),
            Waypoint("carry", above_goal, GRIP_SQUEEZE, _steps_for(lift, above_goal, 6)),
            Waypoint("lower", release, GRIP_SQUEEZE, _steps_for(above_goal, release, 5)),
            Waypoint("settle", release, GRIP_SQUEEZE, 1),
            Waypoint("release", release, C.GRIPPER_OPEN, 3),
            Waypoint("retreat", retreat, C.GRIPPER_OPEN, 4),
        )

    def _lowest_point(self) -> float:
        """Lowest z of the carried object: each geom's centre less half its bounding radius.

        A rough estimate (not the bounding spheres' bottoms), enough for clearance.
        """
        m, d = self.physics.model, self.physics.data
        body = self.physics.index.body[self.task.target]
        geoms = np.flatnonzero(m.geom_bodyid == body)
        return float(min(d.geom_xpos[g][2] - m.geom_rbound[g] * 0.5 for g in geoms))

    @staticmethod
    def _tool_xy_for(goal: np.ndarray, offset: np.ndarray, grasp_angle: float) -> np.ndarray:
        """Tool xy that puts the object at `goal`, by fixed-point iteration.

        The object's `offset` from the tool, measured at waist angle `grasp_angle`, turns with
        the waist.
        """
        xy = goal[:2] - offset[:2]
        for _ in range(10):
            rot = math.atan2(xy[1], xy[0]) - grasp_angle
            c, s = math.cos(rot), math.sin(rot)
            xy = goal[:2] - np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]])
        return xy

    def _push(self, *waypoints: Waypoint) -> None:
        for wp in waypoints:
            if wp.steps > 0:
                self.queue.append(wp)

    # ------------------------------------------------------------------ closed-loop checks
    def _held(self) -> bool:
        left, right = self.physics.finger_contacts(self.task.target)
        return left and right

    def _check(self, finished: str) -> None:
        if finished == "close" and not self._held():
            self._regrasp()
        elif finished == "close":
            self._plan_place()
        elif finished in ("lift", "carry") and not self._held():
            self.queue.clear()
            self._regrasp()

    def _regrasp(self) -> None:
        if self.regrasps >= MAX_REGRASPS:
            self.queue.clear()
            self._push(Waypoint("give_up", self.tool + [0, 0, 0.05], C.GRIPPER_OPEN, 3))
            return
        self.regrasps += 1
        backed_off = self.tool + [0, 0, 0.03]
        grasp = self.task.grasp_point(self.physics)
        above = grasp + [0, 0, HOVER * 0.5]
        self._push(
            Waypoint("reopen", backed_off, C.GRIPPER_OPEN, 3),
            Waypoint("reapproach", above, C.GRIPPER_OPEN, _steps_for(backed_off, above, 3)),
            Waypoint("descend", grasp, C.GRIPPER_OPEN, 4),
            Waypoint("close", grasp, GRIP_SQUEEZE, 3),
        )

    # ------------------------------------------------------------------ execution
    def act(self) -> np.ndarray:
        """The action for this control step.

        Raises:
            UnreachableError: the next tool point is out of the arm's reach.
        """
        if self._segment is None and self.queue:
            wp = self.queue.popleft()
            wp.steps = max(wp.steps, self._steps_for_joint_speed(self.tool, wp.tool))
            self._segment = (self.tool.copy(), self.gripper, wp, 0)
        if self._segment is None:
            self.command_tool = self.tool.copy()
            return self._action(self.tool, self.gripper)
        start_tool, start_grip, wp, k = self._segment
        k += 1
        s = _min_jerk(k / wp.steps)
        tool = start_tool + (wp.tool - start_tool) * s
        grip = start_grip + (wp.gripper - start_grip) * min(1.0, k / max(1, wp.steps - 1))
        self.phase, self.command_tool = wp.name, tool
        action = self._action(tool, grip)
        if k >= wp.steps:
            self.tool, self.gripper = wp.tool.copy(), wp.gripper
            self._segment = None
            self._pending_check = wp.name
        else:
            self._segment = (start_tool, start_grip, wp, k)
            self._pending_check = None
        return action

    def observe(self) -> None:
        """Call after the env stepped: runs the closed-loop check of a finished waypoint."""
        finished, self._pending_check = self._pending_check, None
        if finished:
            self._check(finished)

    @staticmethod
    def _steps_for_joint_speed(a: np.ndarray, b: np.ndarray) -> int:
        """Steps a min-jerk move from a to b needs so that no joint exceeds MAX_JOINT_STEP."""
        path = np.array([kinematics.inverse_pointing_down(a + (b - a) * s) for s in np.linspace(0, 1, 21)])
        rate = np.abs(np.diff(path, axis=0)).max() * 20  # rad per unit of path parameter
        return math.ceil(MIN_JERK_PEAK * rate / MAX_JOINT_STEP)

    def _action(self, tool: np.ndarray, gripper: float) -> np.ndarray:
        q = kinematics.inverse_pointing_down(tool)
        return np.array([*q, gripper], dtype=np.float32)
