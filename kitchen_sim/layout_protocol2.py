"""Protocol 2's starting layouts: ones a policy that does not look cannot guess.

Protocol 1 (`kitchen_sim.layout`) shifts each object by at most 2.5 cm from one hand-placed spot,
and the mean demonstration replayed blind passes 40 % of its episodes. Here the pot, the pan and
the plate trade places among the three spots (any of the six orders), each shifted by up to 4 cm;
the ball lies anywhere free within the arm's comfortable reach (clear of the props and the pan's
handle, and within BALL_PAN_BEARING of the pan's bearing, so that ball_transport's carry fits the
episode); and lid_opening's goal spot is the first of `LID_GOAL_OFFSETS` from the pot that is within
reach and clear of the other props. Every
layout is drawn by rejection sampling against the props' footprints, so nothing overlaps. The
numbers were chosen by measurement on the tuning seeds (results/protocol2.md): the scripted expert
solves the layouts, the blind replay does not.
"""

from __future__ import annotations

import math

import numpy as np

from kitchen_sim.dimensions import BALL, LID, PAN, PLATE, POT, SINK
from kitchen_sim.layout import LID_ON_RANGE, NOMINAL, PAN_YAW_RANGE, Layout

SLOTS = (NOMINAL["pot"], NOMINAL["pan"], NOMINAL["plate"])  # the three spots the round props share
PROPS = ("pot", "pan", "plate")
RADIUS = {"pot": POT["radius"], "pan": PAN["radius"], "plate": PLATE["radius"]}
SLOT_JITTER = 0.04  # +- m per axis about a slot
PROP_CLEARANCE = 0.02  # m between two props' rims
BALL_REACH = (0.28, 0.42)  # m from the waist axis: beyond ~0.43 the arm nears full stretch and slows
BALL_BEARING = 0.9  # +- rad about straight ahead
BALL_PAN_BEARING = 1.2  # rad at most between the ball's and the pan's bearings: a longer carry overruns 60 steps
BALL_CLEARANCE = 0.03  # m between the ball and a prop's rim (room for the fingers)
BALL_POT_CLEARANCE = 0.07  # m from the pot, which stands 7 cm tall with its lid: a ball beside it is knocked on the way
SINK_MARGIN = 0.03  # m kept between the ball and the sink's rim
LID_GOAL_OFFSETS = ((0.12, -0.07), (0.12, 0.07), (0.10, 0.10), (0.10, -0.10))  # tried in order
LID_GOAL_REACH = 0.425  # m: a goal spot farther from the waist axis is not used
LID_GOAL_CLEARANCE = 0.01  # m between the set-down lid and a prop's rim
HANDLE_SPAN = (PAN["radius"], 0.11 + PAN["handle"][0])  # m from the pan's centre, toward the robot
HANDLE_HALF_WIDTH = PAN["handle"][1]
MAX_DRAWS = 10_000


def _apart(p, q, distance: float) -> bool:
    return math.dist(p, q) >= distance


def _handle_distance(p, pan: tuple[float, float], pan_yaw: float) -> float:
    """How far `p` lies from the centre line of the pan's handle (which points toward the robot)."""
    ux, uy = math.cos(pan_yaw), math.sin(pan_yaw)
    along = -((p[0] - pan[0]) * ux + (p[1] - pan[1]) * uy)  # distance along the handle's direction
    along = min(max(along, HANDLE_SPAN[0]), HANDLE_SPAN[1])
    return math.dist(p, (pan[0] - along * ux, pan[1] - along * uy))


def _lid_goal_offset(pos: dict[str, tuple[float, float]], pan_yaw: float) -> tuple[float, float] | None:
    for dx, dy in LID_GOAL_OFFSETS:
        goal = (pos["pot"][0] + dx, pos["pot"][1] + dy)
        if (math.hypot(*goal) <= LID_GOAL_REACH
                and all(_apart(goal, pos[n], RADIUS[n] + LID["radius"] + LID_GOAL_CLEARANCE) for n in ("pan", "plate"))
                and _handle_distance(goal, pos["pan"], pan_yaw) >= LID["radius"] + HANDLE_HALF_WIDTH + LID_GOAL_CLEARANCE):
            return (dx, dy)
    return None


def _in_sink(p) -> bool:
    return (SINK["x"][0] - SINK_MARGIN < p[0] < SINK["x"][1] + SINK_MARGIN
            and SINK["y"][0] - SINK_MARGIN < p[1] < SINK["y"][1] + SINK_MARGIN)


def sample_layout_protocol2(rng: np.random.Generator) -> Layout:
    """Draw a protocol 2 layout from `rng` (the env's `np_random`).

    Raises:
        RuntimeError: no layout fitted in MAX_DRAWS draws (the constants above contradict each other).
    """
    for _ in range(MAX_DRAWS):
        order = rng.permutation(len(SLOTS))
        pos = {name: (SLOTS[slot][0] + float(rng.uniform(-SLOT_JITTER, SLOT_JITTER)),
                      SLOTS[slot][1] + float(rng.uniform(-SLOT_JITTER, SLOT_JITTER)))
               for name, slot in zip(PROPS, order, strict=True)}
        if not all(_apart(pos[a], pos[b], RADIUS[a] + RADIUS[b] + PROP_CLEARANCE)
                   for i, a in enumerate(PROPS) for b in PROPS[i + 1:]):
            continue
        pan_yaw = math.atan2(pos["pan"][1], pos["pan"][0]) + float(rng.uniform(-PAN_YAW_RANGE, PAN_YAW_RANGE))
        goal_offset = _lid_goal_offset(pos, pan_yaw)
        if goal_offset is None:
            continue
        goal = (pos["pot"][0] + goal_offset[0], pos["pot"][1] + goal_offset[1])
        reach, bearing = float(rng.uniform(*BALL_REACH)), float(rng.uniform(-BALL_BEARING, BALL_BEARING))
        ball = (reach * math.cos(bearing), reach * math.sin(bearing))
        if (_in_sink(ball) or abs(bearing - math.atan2(pos["pan"][1], pos["pan"][0])) > BALL_PAN_BEARING
                or not _apart(ball, goal, LID["radius"] + BALL["radius"] + BALL_CLEARANCE)
                or not all(_apart(ball, pos[n], RADIUS[n] + BALL["radius"] + BALL_CLEARANCE) for n in PROPS)
                or not _apart(ball, pos["pot"], RADIUS["pot"] + BALL["radius"] + BALL_POT_CLEARANCE)
                or _handle_distance(ball, pos["pan"], pan_yaw) < BALL["radius"] + HANDLE_HALF_WIDTH + BALL_CLEARANCE):
            continue
        lid_a = tuple(float(v) for v in rng.uniform(-LID_ON_RANGE, LID_ON_RANGE, size=2))
        lid_b = tuple(float(v) for v in rng.uniform(-LID_ON_RANGE, LID_ON_RANGE, size=2))
        yaws = {n: float(rng.uniform(-math.pi, math.pi)) for n in ("pot", "plate", "lid_a", "lid_b", "ball")}
        return Layout(pos["pot"], pos["pan"], pan_yaw, pos["plate"], ball, lid_a, lid_b, yaws, goal_offset)
    raise RuntimeError(f"no protocol 2 layout fitted in {MAX_DRAWS} draws; the constants of "
                       "kitchen_sim/layout_protocol2.py contradict each other")
