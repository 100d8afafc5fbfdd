"""Friction grasps: each graspable object is pinched by the two pads, lifted 5 cm and held 2 s
without slipping, through the env's own actuation (no welds exist; see test_scenes)."""

from __future__ import annotations

import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim.experts import GRIP_SQUEEZE
from tests.kitchen_sim.scripted import move_tool, pick

# object -> a task whose target it is (the expert's pick phases grasp it there), its body, and
# the grasped part whose height is measured (the pan hangs from its handle, so its centre sags)
GRASPABLE = {
    "ball": ("ball_transport", "ball", "ball_geom"),
    "lid_a knob": ("lid_opening", "lid_a", "lid_a_knob"),
    "lid_b knob": ("lid_closing", "lid_b", "lid_b_knob"),
    "pan handle": ("pan_transport", "pan", "pan_handle"),
}
LIFT = 0.05
HOLD_STEPS = 20  # 2 s at 10 Hz


@pytest.mark.parametrize("name", list(GRASPABLE))
@pytest.mark.parametrize("seed", [11])
def test_friction_grasp_lifts_and_holds(task_env, name, seed):
    task, body, part = GRASPABLE[name]
    env = task_env(task)
    p = env.physics
    height = lambda: float(p.data.geom(part).xpos[2])  # noqa: E731
    env.reset(seed=seed)
    start_z, start_body_z = height(), p.pos(body)[2]
    expert, ep = pick(env, seed)
    assert all(p.finger_contacts(body)), "both pads touch after closing"
    top = move_tool(env, ep, expert.tool.copy(), expert.tool + [0, 0, LIFT], GRIP_SQUEEZE, steps=5)
    lifted_z = height()
    assert lifted_z - start_z >= 0.04, f"{name} rose only {lifted_z - start_z:.3f} m"
    assert p.pos(body)[2] - start_body_z >= 0.03, f"{body} as a whole left its support"
    heights, contacts, fingers = [], [], []
    for _ in range(HOLD_STEPS):
        move_tool(env, ep, top, top, GRIP_SQUEEZE, steps=1)
        heights.append(height())
        contacts.append(p.finger_contacts(body))
        fingers.append(p.arm_state()[4])
    assert max(abs(h - lifted_z) for h in heights) < 0.01, "slipped during the hold"
    assert min(heights) - start_z >= 0.04
    assert all(left and right for left, right in contacts), "a pad lost contact during the hold"
    # the pads stopped on the object: the gripper is commanded closed but cannot get there
    assert min(fingers) > C.GRIPPER_CLOSED + 0.002
    assert ep.info["stages"]["grasped"] and ep.info["stages"]["lifted"]
    assert not ep.terminated


def test_released_object_falls(task_env):
    """The converse: open the gripper mid-air and the ball drops (nothing but friction held it)."""
    env = task_env("ball_transport")
    p = env.physics
    expert, ep = pick(env, 12)
    tool = move_tool(env, ep, expert.tool.copy(), expert.tool + [0, 0, LIFT], GRIP_SQUEEZE, steps=5)
    high = p.pos("ball")[2]
    move_tool(env, ep, tool, tool, C.GRIPPER_OPEN, steps=5)
    assert p.pos("ball")[2] < high - 0.03
    assert not any(p.finger_contacts("ball"))
