"""The `props_cm` factor: it moves, in the images only, exactly the props a task never touches nor aims at."""

from __future__ import annotations

import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim.env import KitchenEnv
from kitchen_sim.tasks import make_task
from kitchen_sim.visual import ViewRenderer, VisualPerturbation, VisualRanges
from kitchen_sim.visual.props import SUPPORTS, free_groups, prop_offsets
from tests.kitchen_sim.segmentation import geom_per_pixel


def test_free_groups_leave_out_the_target_its_support_and_the_goals_anchor():
    assert free_groups("ball_transport") == [("pot", "lid_a"), ("plate", "lid_b")]
    assert free_groups("lid_opening") == [("pan",), ("plate", "lid_b"), ("ball",)]
    for task in C.TASK_NAMES:
        t = make_task(task)
        moved = {body for group in free_groups(task) for body in group}
        assert t.target not in moved and t.anchor not in moved and SUPPORTS.get(t.target) not in moved
        assert moved, task  # every task has a prop it never needs


def test_a_group_moves_as_one_and_sizes_stay_in_range():
    rng = np.random.default_rng(0)
    for _ in range(50):
        offsets = prop_offsets(rng, "lid_transport", 2.5)
        assert offsets["pot"] == offsets["lid_a"]
        assert all(abs(v) <= 0.025 for o in offsets.values() for v in o)
    exact = prop_offsets(np.random.default_rng(1), "lid_transport", 2.5, exact=True)
    assert all(np.hypot(*o) == pytest.approx(0.025) for o in exact.values())
    assert set(exact) == {"pot", "lid_a", "pan", "ball"}


def test_the_draw_needs_the_task_and_old_records_read_the_same():
    with pytest.raises(ValueError, match="pass the task"):
        VisualRanges(props_cm=2).sample([0])
    assert "props_cm" not in VisualRanges(light=0.2).to_json()  # the records written before the factor
    assert "props" not in VisualRanges(light=0.2).sample([0]).to_json()
    drawn = VisualRanges(props_cm=2, colours=0.1).sample([3, 1], task="ball_transport")
    assert VisualPerturbation.from_json(drawn.to_json()) == drawn
    assert drawn.colours == VisualRanges(colours=0.1).sample([3, 1]).colours  # the other factors draw as before
    with pytest.raises(ValueError, match="props_cm must be from 0 to"):
        VisualRanges(props_cm=6)


def _geom_pixels(views: ViewRenderer, camera: str, bodies: tuple[str, ...]) -> np.ndarray:
    """Whether each pixel of the renderer's last state shows a geom of `bodies`."""
    m = views.model
    ids = [i for i in range(m.ngeom) if m.body(m.geom_bodyid[i]).name in bodies]
    return np.isin(geom_per_pixel(views, camera), ids)


def test_only_the_free_props_move_in_the_image_and_the_state_is_left_alone():
    env = KitchenEnv("ball_transport")
    env.reset(seed=5)
    qpos, qvel = env.physics.data.qpos.copy(), env.physics.data.qvel.copy()
    env.close()
    given = qpos.copy()
    views = ViewRenderer()
    try:
        needed = ("ball", "pan")
        views.apply(VisualPerturbation())
        views.render(qpos, qvel)
        before = {b: _geom_pixels(views, "top", (b,)) for b in ("lid_a", "lid_b", *needed)}  # the lids cover pot and plate
        views.apply(VisualRanges(props_cm=3).sample([0], exact=True, task="ball_transport"))
        views.render(qpos, qvel)
        after = {b: _geom_pixels(views, "top", (b,)) for b in before}
    finally:
        views.close()
    assert not np.array_equal(before["lid_a"], after["lid_a"]) and not np.array_equal(before["lid_b"], after["lid_b"])
    for body in needed:
        assert np.array_equal(before[body], after[body]), body
    assert np.array_equal(qpos, given)  # the state given was copied, not edited
