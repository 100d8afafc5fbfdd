"""Visual-only distractor objects: the scene model with hidden slots for them, and where they stand.

`visual_model()` is the benchmark scene plus one static body holding MAX_DISTRACTORS geoms that
collide with nothing (contype = conaffinity = 0), hidden under the counter until a perturbation
puts them on it. It is used for rendering only; the env's physics runs on its own model.
`place_distractors` draws objects on the free parts of the counter that the top camera sees, clear
of the sink, the robot's base and either every prop's protocol 1 spawn area (no layout given: how
every protocol 1 result was rendered) or the props, the pan's handle and the goal spot of the
episode's own layout (protocol 2, whose props can stand anywhere on the counter).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.dimensions import BALL, LID, PAN, PLATE, POT, SINK
from kitchen_sim.layout import LID_OPENING_GOAL_OFFSET, POSITION_RANGE, Layout
from kitchen_sim.scene import load_model
from kitchen_sim.visual.perturbation import DISTRACTOR_SHAPES, Distractor

MAX_DISTRACTORS = 8
SLOT_BODY = "distractors"
HIDDEN_POS = (0.3, 0.0, -0.5)  # under the counter: no camera sees it

AREA_X, AREA_Y = (0.08, 0.62), (-0.45, 0.30)  # the counter in the top camera's view (m)
HALF_SIZE = (0.015, 0.03)  # m, footprint half extent (radius) of a distractor
HALF_HEIGHT = (0.01, 0.03)  # m
GAP = 0.02  # m between a distractor and a keep-out area or another distractor
MARGIN = 0.01  # m added to a prop's own radius when the layout is known
HANDLE_REACH = 0.11  # m from the pan's rim along its handle, toward the robot
BALL_MARGIN = 0.03  # m kept clear around the ball (room for the fingers, as protocol 2's BALL_CLEARANCE)
TRIES = 500


def slot_name(i: int) -> str:
    return f"distractor{i}"


def visual_model() -> mujoco.MjModel:
    """The scene with MAX_DISTRACTORS hidden, collision-free distractor slots.

    The model's statistics (extent, centre: they scale the clipping planes) are those of the plain
    scene, so with every slot hidden it renders exactly as `load_model()` does.
    """
    spec = mujoco.MjSpec.from_file(str(C.SCENE_XML))
    body = spec.worldbody.add_body(name=SLOT_BODY)
    for i in range(MAX_DISTRACTORS):
        body.add_geom(name=slot_name(i), type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.01, 0.01],
                      pos=list(HIDDEN_POS), rgba=[0.5, 0.5, 0.5, 0.0], contype=0, conaffinity=0, mass=0.0)
    model = spec.compile()
    plain = load_model()
    model.stat.extent, model.stat.center[:] = plain.stat.extent, plain.stat.center
    model.stat.meaninertia, model.stat.meanmass, model.stat.meansize = (
        plain.stat.meaninertia, plain.stat.meanmass, plain.stat.meansize)
    return model


def keep_out(layout: Layout | None = None) -> list[tuple[float, float, float]]:
    """Discs (x, y, radius) no distractor may touch (the sink is kept out apart).

    Without `layout`: every prop's protocol 1 spawn area, the lid-opening goal, the pan's handle
    and the robot's base. With it: the episode's own props, the pan's handle (a row of discs), the
    ball (with room for the fingers), the lid-opening goal spot and the robot's base.
    """
    if layout is not None:
        return layout_keep_out(layout)
    spread = POSITION_RANGE * math.sqrt(2)
    px, py = PAN["pos"]
    reach = PAN["radius"] + 2 * PAN["handle"][0]
    handle = (px - reach * px / math.hypot(px, py), py - reach * py / math.hypot(px, py))
    goal = (POT["pos"][0] + LID_OPENING_GOAL_OFFSET[0], POT["pos"][1] + LID_OPENING_GOAL_OFFSET[1])
    return [(*POT["pos"], LID["radius"] + spread), (*PLATE["pos"], LID["radius"] + spread),
            (*PAN["pos"], PAN["radius"] + spread), (*handle, 0.03 + spread), (*BALL["pos"], BALL["radius"] + spread),
            (*goal, 0.06), (0.0, 0.0, 0.12)]


def layout_keep_out(layout: Layout) -> list[tuple[float, float, float]]:
    """:func:`keep_out` of one episode's layout."""
    ux, uy = math.cos(layout.pan_yaw), math.sin(layout.pan_yaw)  # the handle points from the pan to the robot
    handle = [(layout.pan[0] - along * ux, layout.pan[1] - along * uy, PAN["handle"][1] + MARGIN)
              for along in np.linspace(PAN["radius"], PAN["radius"] + HANDLE_REACH, 5)]
    return [(*layout.pot, max(POT["radius"], LID["radius"]) + MARGIN), (*layout.plate, PLATE["radius"] + MARGIN),
            (*layout.pan, PAN["radius"] + MARGIN), *handle, (*layout.ball, BALL["radius"] + BALL_MARGIN),
            (*layout.lid_opening_goal, LID["radius"] + MARGIN), (0.0, 0.0, 0.12)]


def _in_sink(x: float, y: float, radius: float) -> bool:
    return (SINK["x"][0] - radius < x < SINK["x"][1] + radius) and (SINK["y"][0] - radius < y < SINK["y"][1] + radius)


def place_distractors(rng: np.random.Generator, n: int, layout: Layout | None = None) -> tuple[Distractor, ...]:
    """`n` distractors of the shapes in turn (box, cylinder, sphere, box, ...), drawn from `rng`,
    clear of :func:`keep_out` (of `layout`'s props when given).

    Raises:
        ValueError: `n` is outside [0, MAX_DISTRACTORS].
        RuntimeError: no free spot was found (cannot happen within MAX_DISTRACTORS; a guard).
    """
    if not 0 <= n <= MAX_DISTRACTORS:
        raise ValueError(f"distractors must be from 0 to {MAX_DISTRACTORS}, got {n}")
    discs = keep_out(layout)
    placed: list[Distractor] = []
    for i in range(n):
        shape = DISTRACTOR_SHAPES[i % len(DISTRACTOR_SHAPES)]
        for _ in range(TRIES):
            radius = float(rng.uniform(*HALF_SIZE))
            x, y = float(rng.uniform(*AREA_X)), float(rng.uniform(*AREA_Y))
            clear = all(math.hypot(x - cx, y - cy) > r + radius + GAP for cx, cy, r in discs)
            if clear and not _in_sink(x, y, radius + GAP):
                break
        else:
            raise RuntimeError(f"no free spot on the counter for distractor {i + 1} of {n}")
        half = radius if shape == "sphere" else float(rng.uniform(*HALF_HEIGHT))
        side = radius * float(rng.uniform(0.6, 1.0))
        size = {"box": (radius, side, half), "cylinder": (radius, half, 0.0), "sphere": (radius, 0.0, 0.0)}[shape]
        rgb = tuple(float(v) for v in rng.uniform(0.1, 0.9, 3))
        placed.append(Distractor(shape, (x, y), size, float(rng.uniform(-math.pi, math.pi)), rgb))
        discs.append((x, y, math.hypot(radius, side)))
    return tuple(placed)
