"""Ways to fool a success test, each shown to fool the single-frame, pads-only test the benchmark
used to have (the old conditions all hold at the last step) and shown to read as failure now."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim.dimensions import BALL
from kitchen_sim.seeds import DEMO
from kitchen_sim.tasks import StageTracker
from kitchen_sim.tasks.geometry import SINK_CENTER, SINK_FLOOR_Z
from tests.kitchen_sim.scripted import Episode, expert_for, move_tool, run_expert

RAIL_ABOVE_TOOL = 0.0226  # m: the gripper rail's lowest face above the tool point, pointing down


def _old_predicate_holds(env, ep: Episode) -> bool:
    """The old success test at the last step: lifted, placed, neither pad touching, at rest now."""
    p, t = env.physics, env.task
    left, right = p.finger_contacts(t.target)
    lifted = any(i["stages"]["lifted"] for i in ep.infos)
    return bool(lifted and t.placed(p, env.layout) and not (left or right) and p.at_rest(t.target))


def _teleport(env, name: str, pos) -> None:
    p = env.physics
    a = p.index.free_qpos[name]
    p.data.qpos[a:a + 3] = pos
    p.data.qvel[p.index.free_qvel[name]:p.index.free_qvel[name] + 6] = 0
    mujoco.mj_forward(p.model, p.data)


def test_a_ball_pinned_in_the_pan_by_the_gripper_rail_is_not_released(task_env):
    """The pads straddle the ball (open gripper) while the rail between them holds it down."""
    env = task_env("ball_transport")
    env.reset(seed=DEMO.first("ball_transport"))
    expert = expert_for(env)
    ep = run_expert(env, expert, stop=lambda e, step: e.phase == "retreat")
    ball = env.physics.pos("ball")
    above = np.array([*ball[:2], ball[2] + 0.08])
    pin = np.array([*ball[:2], ball[2] + BALL["radius"] - RAIL_ABOVE_TOOL - 0.004])
    move_tool(env, ep, expert.tool, above, C.GRIPPER_OPEN, steps=4)
    move_tool(env, ep, above, pin, C.GRIPPER_OPEN, steps=4)
    while len(ep.infos) < C.EPISODE_STEPS:
        move_tool(env, ep, pin, pin, C.GRIPPER_OPEN, steps=1)
    assert ep.truncated
    assert env.physics.robot_touches("ball") and not any(env.physics.finger_contacts("ball"))
    assert _old_predicate_holds(env, ep), "the old test is fooled"
    assert ep.info["is_success"] is False and ep.info["stages"]["released"] is False


@pytest.mark.parametrize("task", ["ball_transport", "lid_closing"])
def test_a_goal_on_a_pan_that_was_pushed_away_does_not_count(task_env, task):
    """The pan is shoved 5 cm after the episode starts; the object then lands on it perfectly."""
    env = task_env(task)
    env.reset(seed=DEMO.first(task))
    pan = env.physics.pos("pan")
    _teleport(env, "pan", pan + [-0.05, 0.0, 0.0])  # what a push would leave, done exactly
    ep = run_expert(env, expert_for(env))
    assert ep.truncated and _old_predicate_holds(env, ep), "the old test is fooled"
    assert ep.info["stages"]["placed"] is False and ep.info["is_success"] is False


def test_a_goal_on_a_pan_in_the_sink_does_not_count(task_env):
    env = task_env("ball_transport")
    env.reset(seed=DEMO.first("ball_transport"))
    tracker = StageTracker(env.task, env.physics, env.layout)
    in_sink = np.array([*SINK_CENTER, SINK_FLOOR_Z])
    _teleport(env, "pan", in_sink)
    _teleport(env, "ball", in_sink + [0, 0, 0.03])
    for _ in range(10):
        env.physics.step(env.physics.arm_state())
    assert env.task.placed(env.physics, env.layout), "the ball lies in the pan"
    stages, _ = tracker.update()
    assert not tracker.anchor_in_place() and stages["placed"] is False


def test_an_object_that_only_just_stopped_is_not_at_rest(task_env):
    """The expert starts 20 steps late, so the lid lands in the sink in the last 0.3 s."""
    env = task_env("lid_transport")
    env.reset(seed=DEMO.first("lid_transport"))
    ep = Episode()
    hold = env.physics.arm_state()
    for _ in range(20):
        ep.step(env, hold)
    ep = run_expert(env, expert_for(env), ep=ep)
    assert ep.truncated and _old_predicate_holds(env, ep), "the old test is fooled"
    assert ep.info["stages"]["placed"] and ep.info["stages"]["released"]
    assert ep.info["is_success"] is False


def test_a_raw_env_refuses_to_step_past_the_episode(task_env):
    import gymnasium as gym

    env = task_env("lid_opening")
    env.reset(seed=DEMO.first("lid_opening"))
    hold = env.physics.arm_state()
    for _ in range(C.EPISODE_STEPS):
        *_, truncated, _ = env.step(hold)
    assert truncated
    with pytest.raises(gym.error.ResetNeeded, match="ended after 60 steps"):
        env.step(hold)
