"""The five tasks: the expert succeeds and is deterministic; the strict success predicate is not
fooled by a lift-and-put-back, a stop before release, a release beside the goal, or a hold."""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import TASK_NAMES
from kitchen_sim import constants as C
from kitchen_sim.dimensions import PAN
from kitchen_sim.experts import GRIP_SQUEEZE
from kitchen_sim.recording import record_episode
from kitchen_sim.seeds import DEMO
from kitchen_sim.tasks import STAGES, lid_closing, lid_opening
from kitchen_sim.tasks.geometry import LID_REST_Z, SINK_CENTER, SINK_HALF
from tests.kitchen_sim.scripted import (
    Episode,
    expert_for,
    move_tool,
    pick,
    run_expert,
    task_copy,
)

SEEDS = {t: DEMO.seeds(t, 3) for t in TASK_NAMES}


@functools.cache
def expert_episode(envs, task: str, seed: int):
    return record_episode(task, seed, render=False, envs=envs)


# ---------------------------------------------------------------------------- the expert
@pytest.mark.parametrize("task, seed", [(t, s) for t in TASK_NAMES for s in SEEDS[t]])
def test_expert_succeeds_on_demo_seeds(env_pool, task, seed):
    ep = expert_episode(env_pool, task, seed)
    assert ep.success, f"{task} seed {seed}: stages {ep.stages}, phases {ep.phases[-5:]}"
    assert all(ep.stages[s] for s in STAGES)
    assert len(ep.action) == C.EPISODE_STEPS
    assert np.all(ep.action >= C.ACTION_LOW) and np.all(ep.action <= C.ACTION_HIGH)
    assert seed < 1_000_000  # demonstration seeds


@pytest.mark.parametrize("task", TASK_NAMES)
def test_expert_is_deterministic_bit_for_bit(env_pool, task):
    """Same (task, seed) twice, the second time in a freshly built env: identical episode."""
    seed = SEEDS[task][0]
    first = expert_episode(env_pool, task, seed)
    again = record_episode(task, seed, render=False)  # no pool: a new env, renderer and model
    assert np.array_equal(first.action, again.action)
    assert np.array_equal(first.sim_qpos, again.sim_qpos)
    assert np.array_equal(first.sim_qvel, again.sim_qvel)
    assert np.array_equal(first.sim_time, again.sim_time)
    assert np.array_equal(first.qpos_obs, again.qpos_obs)
    assert first.phases == again.phases and first.stages == again.stages


# ---------------------------------------------------------------------------- predicates
def _assert_failed(ep: Episode, **stages):
    assert ep.info["is_success"] is False, ep.info["stages"]
    assert all(r == 0.0 for r in ep.rewards)
    for name, value in stages.items():
        assert ep.info["stages"][name] is value, (name, ep.info["stages"])


@pytest.mark.parametrize("task", TASK_NAMES)
def test_lift_and_put_back_is_not_success(task_env, task):
    env = task_env(task)
    p, target = env.physics, env.task.target
    seed = SEEDS[task][0]
    env.reset(seed=seed)
    start = p.pos(target)
    expert, ep = pick(env, seed)
    grasp = expert.tool.copy()
    top = move_tool(env, ep, grasp, grasp + [0, 0, 0.06], GRIP_SQUEEZE, steps=6)
    move_tool(env, ep, top, grasp + [0, 0, 0.005], GRIP_SQUEEZE, steps=6)
    move_tool(env, ep, grasp, grasp, C.GRIPPER_OPEN, steps=3)
    move_tool(env, ep, grasp, grasp + [0, 0, 0.08], C.GRIPPER_OPEN, steps=4)
    while len(ep.infos) < C.EPISODE_STEPS:
        move_tool(env, ep, grasp + [0, 0, 0.08], grasp + [0, 0, 0.08], C.GRIPPER_OPEN, steps=1)
    assert ep.truncated
    assert any(i["stages"]["lifted"] for i in ep.infos)
    assert np.linalg.norm(p.pos(target)[:2] - start[:2]) < 0.03, "put back where it started"
    assert p.at_rest(target)
    _assert_failed(ep, lifted=True, released=True, placed=False)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_stopping_before_release_is_not_success(task_env, task):
    """The expert carried it to the goal, but the episode ends before the gripper opens."""
    env = task_env(task)
    env.reset(seed=SEEDS[task][0])
    ep = run_expert(env, expert_for(env), stop=lambda expert, step: expert.phase == "release")
    assert len(ep.infos) < C.EPISODE_STEPS
    _assert_failed(ep, lifted=True, released=False)


def _goal_centre(env) -> np.ndarray:
    """The centre of the region `placed` tests (lid_opening's expert aims at a free spot in it)."""
    if env.task.name == "lid_opening":
        return np.array([*env.layout.lid_opening_goal, LID_REST_Z])
    return env.task.goal_position(env.physics, env.layout)


def beside(task: str, env):
    """A goal just outside the real one, as the expert sees it (the env's task is untouched)."""
    def shifted(physics, layout, _orig=None):
        goal = _goal_centre(env) if task == "lid_opening" else _orig(physics, layout)
        if task == "lid_opening":  # 1 cm beyond the goal radius, toward the plate (+x: reach limit)
            return goal + [0, -(lid_opening.GOAL_RADIUS + 0.01), 0]
        if task == "lid_closing":  # off-centre on the pan's rim, twice the tolerance
            return goal + [2 * lid_closing.CENTRE_TOLERANCE, 0, 0]
        if task == "ball_transport":  # just past the pan's rim
            return goal + [0.09, 0, 0]
        if task == "lid_transport":  # on the counter, just in front of the sink
            return np.array([SINK_CENTER[0] + SINK_HALF[0] + 0.08, SINK_CENTER[1], LID_REST_Z])
        if task == "pan_transport":  # on the counter, its rim 2 cm in front of the sink
            x = SINK_CENTER[0] + SINK_HALF[0] + PAN["radius"] + 0.02
            return np.array([x, SINK_CENTER[1], 0.0])
        raise AssertionError(task)
    return shifted


@pytest.mark.parametrize("task", TASK_NAMES)
def test_release_just_outside_the_goal_is_not_success(task_env, task):
    env = task_env(task)
    env.reset(seed=SEEDS[task][0])
    fake = task_copy(env)
    fake.goal_position = functools.partial(beside(task, env), _orig=env.task.goal_position)
    ep = run_expert(env, expert_for(env, fake))
    p, target = env.physics, env.task.target
    intended = fake.goal_position(p, env.layout)
    assert np.linalg.norm(p.pos(target)[:2] - intended[:2]) < 0.03, "the expert put it where told"
    xy = p.pos(target)[:2]
    if task in ("lid_transport", "pan_transport"):  # the goal is the sink: distance to the basin
        miss = np.linalg.norm(np.maximum(np.abs(xy - SINK_CENTER) - SINK_HALF, 0))
    else:
        miss = np.linalg.norm(xy - _goal_centre(env)[:2])
    assert miss < 0.1, "just outside the goal, not far away"
    assert p.at_rest(target)
    _assert_failed(ep, lifted=True, released=True, placed=False)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_holding_it_at_the_goal_is_not_success(task_env, task):
    """The expert lowers the object onto its goal and never opens the gripper."""
    env = task_env(task)
    env.reset(seed=SEEDS[task][0])
    holder = task_copy(env, release_drop=0.0)  # lower all the way onto the goal
    expert = expert_for(env, holder)
    plan = expert._plan_place

    def plan_without_release():
        plan()
        kept = [wp for wp in expert.queue if wp.name not in ("release", "retreat")]
        expert.queue.clear()
        expert.queue.extend(kept)

    expert._plan_place = plan_without_release
    ep = run_expert(env, expert)
    assert ep.truncated and len(ep.infos) == C.EPISODE_STEPS
    assert all(env.physics.finger_contacts(env.task.target))
    _assert_failed(ep, lifted=True, placed=True, released=False)


# ---------------------------------------------------------------------------- placement geometry
# task -> (shift still inside the goal, shift just outside it), along +x, metres
BOUNDARY = {
    "lid_opening": (lid_opening.GOAL_RADIUS - 0.01, lid_opening.GOAL_RADIUS + 0.005),
    "lid_closing": (lid_closing.CENTRE_TOLERANCE - 0.005, lid_closing.CENTRE_TOLERANCE + 0.003),
    "ball_transport": (0.03, 0.055),
    "lid_transport": (SINK_HALF[0] - 0.035, SINK_HALF[0] - 0.025),
    "pan_transport": (SINK_HALF[0] - 0.055, SINK_HALF[0] - 0.045),
}


def _teleport(env, name: str, pos: np.ndarray, tilt: float = 0.0) -> None:
    p = env.physics
    a = p.index.free_qpos[name]
    p.data.qpos[a:a + 3] = pos
    p.data.qpos[a + 3:a + 7] = [np.cos(tilt / 2), np.sin(tilt / 2), 0, 0]
    p.data.qvel[:] = 0
    mujoco.mj_forward(p.model, p.data)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_placed_predicate_has_a_sharp_boundary(task_env, task):
    """Object set exactly at its goal pose: placed; nudged within tolerance: placed; just beyond,
    hovering 5 cm above, or (lids) tilted: not placed."""
    env = task_env(task)
    env.reset(seed=SEEDS[task][1])
    t, target = env.task, env.task.target
    goal = _goal_centre(env).copy()
    inside, outside = BOUNDARY[task]
    cases = {"at goal": (goal, 0.0, True), "inside": (goal + [inside, 0, 0], 0.0, True),
             "outside": (goal + [outside, 0, 0], 0.0, False),
             "hovering": (goal + [0, 0, 0.05], 0.0, False)}
    if target.startswith("lid") and task != "lid_transport":
        cases["tilted"] = (goal, 0.3, False)
    got = {}
    for case, (pos, tilt, _) in cases.items():
        _teleport(env, target, pos, tilt)
        got[case] = bool(t.placed(env.physics, env.layout))
    assert got == {case: want for case, (_, _, want) in cases.items()}


# ---------------------------------------------------------------------------- lid_opening set-down
def test_lid_opening_sets_the_lid_down_on_free_counter_inside_the_goal(task_env):
    """Where the goal circle's centre would overlap lid B, the pot or the ball, or lies at the arm's
    full stretch, the set-down spot moves (at most MAX_SHIFT) to free counter nearer the robot."""
    from kitchen_sim.dimensions import BALL, LID, POT

    env = task_env("lid_opening")
    p, moved = env.physics, 0
    for seed in DEMO.seeds("lid_opening", 220, skip=100):  # demo seeds 142, 274, 306 were tight
        env.reset(seed=seed)
        goal = np.asarray(env.layout.lid_opening_goal)
        spot = env.task.goal_position(p, env.layout)[:2]
        assert np.linalg.norm(spot - goal) <= lid_opening.MAX_SHIFT + 1e-9
        for body, radius in (("lid_b", LID["radius"]), ("pot", POT["radius"]), ("ball", BALL["radius"])):
            assert np.linalg.norm(spot - p.pos(body)[:2]) > LID["radius"] + radius, (seed, body)
        # reach gives way to clearance, but the spot stays about as near as REACH_LIMIT or the goal
        near = max(lid_opening.REACH_LIMIT, np.linalg.norm(goal)) + lid_opening.CLEARANCE
        assert np.linalg.norm(spot) <= near, seed
        moved += np.linalg.norm(spot - goal) > 0.005
    assert 0 < moved < 110, "some layouts need a shift of over 5 mm, most do not"
