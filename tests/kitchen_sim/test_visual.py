"""Visual randomisation: each factor changes what it should and nothing else; draws are seeded."""

from __future__ import annotations

import math

import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim.env import KitchenEnv
from kitchen_sim.experts import ScriptedExpert
from kitchen_sim.visual import CameraOffset, LightChange, ViewRenderer, VisualPerturbation, VisualRanges
from kitchen_sim.visual.distractors import MAX_DISTRACTORS, keep_out, slot_name
from kitchen_sim.visual.perturbation import COLOUR_GROUPS
from tests.kitchen_sim.segmentation import geom_per_pixel

GEOMETRY = ("geom_pos", "geom_quat", "geom_size", "geom_type", "cam_pos", "cam_quat", "body_pos", "body_quat")


@pytest.fixture(scope="module")
def states():
    """Three states of an expert episode (start, mid-reach, carrying) and the env's own images."""
    env = KitchenEnv("lid_closing")
    obs, _ = env.reset(seed=3)
    expert = ScriptedExpert(env.task, env.physics, env.layout)
    out = []
    for t in range(40):
        if t in (0, 8, 30):
            d = env.physics.data
            out.append((d.qpos.copy(), d.qvel.copy(), obs["pixels"]))
        obs, *_ = env.step(expert.act())
        expert.observe()
    env.close()
    return out


@pytest.fixture(scope="module")
def views():
    v = ViewRenderer()
    yield v
    v.close()


def _render(views, perturbation, state):
    views.apply(perturbation)
    return views.render(state[0], state[1])


def test_nothing_perturbed_renders_exactly_the_envs_images(views, states):
    for state in states:
        images = _render(views, VisualPerturbation(), state)
        for cam in C.CAMERAS:
            assert np.abs(images[cam].astype(int) - state[2][cam]).max() <= 1, cam


@pytest.mark.parametrize("camera", C.CAMERAS)
def test_a_camera_offset_changes_that_cameras_image_only(views, states, camera):
    nominal = _render(views, VisualPerturbation(), states[1])
    turned = _render(views, VisualPerturbation(cameras={camera: CameraOffset(rotation=(0.0, 0.05, 0.02))}), states[1])
    moved = _render(views, VisualPerturbation(cameras={camera: CameraOffset(shift=(0.02, 0.0, 0.01))}), states[1])
    for cam in C.CAMERAS:
        for changed in (turned, moved):
            diff = np.abs(changed[cam].astype(int) - nominal[cam]).mean()
            assert (diff > 1.0) if cam == camera else (diff == 0), (cam, diff)


def test_colours_change_colours_and_no_geometry(views, states):
    nominal = _render(views, VisualPerturbation(), states[1])
    nominal_model = {k: getattr(views.model, k).copy() for k in GEOMETRY}
    seg = {cam: geom_per_pixel(views, cam) for cam in C.CAMERAS}
    p = VisualRanges(colours=0.3).sample([5])
    assert set(p.colours) == set(COLOUR_GROUPS) and not p.cameras and not p.distractors
    assert p.light == LightChange()
    shifted = _render(views, p, states[1])
    for key, value in nominal_model.items():
        assert np.array_equal(getattr(views.model, key), value), key
    for cam in C.CAMERAS:
        assert np.array_equal(geom_per_pixel(views, cam), seg[cam]), cam  # every pixel shows the same geom
        assert np.abs(shifted[cam].astype(int) - nominal[cam]).mean() > 3, cam
    robot = views.model.body(C.ROBOT_ROOT_BODY).id
    robot_geoms = np.flatnonzero(views.model.body_rootid[views.model.geom_bodyid] == robot)
    assert np.array_equal(views.model.geom_rgba[robot_geoms], views._nominal["geom_rgba"][robot_geoms])


def test_light_changes_brightness_and_no_geometry_or_colour(views, states):
    nominal = _render(views, VisualPerturbation(), states[0])
    seg = geom_per_pixel(views, "side")
    dim = _render(views, VisualRanges(light=0.5).sample([1], exact=True), states[0])
    assert np.array_equal(geom_per_pixel(views, "side"), seg)
    assert np.array_equal(views.model.geom_rgba, views._nominal["geom_rgba"])
    assert np.array_equal(views.model.mat_rgba, views._nominal["mat_rgba"])
    for cam in C.CAMERAS:
        assert np.abs(dim[cam].astype(int) - nominal[cam]).mean() > 3, cam
    darker = _render(views, VisualPerturbation(light=LightChange(scale=0.5)), states[0])
    assert all(darker[cam].mean() < nominal[cam].mean() - 10 for cam in C.CAMERAS)


def test_protocol_2_distractors_keep_clear_of_the_episodes_own_props_where_protocol_1_areas_do_not():
    from kitchen_sim.layout import Layout
    from kitchen_sim.protocols import episode_layout
    from kitchen_sim.visual.distractors import layout_keep_out

    def touching(distractors, layout: Layout) -> int:  # distractors over a prop, the ball or the goal spot
        return sum(math.hypot(d.pos[0] - x, d.pos[1] - y) < r + d.size[0]
                   for d in distractors for x, y, r in layout_keep_out(layout)[:-1])

    seeds = range(2_000_000, 2_000_060)
    blind, aware = 0, 0
    for seed in seeds:
        layout = episode_layout(2, seed)
        blind += touching(VisualRanges(distractors=6).sample([seed]).distractors, layout)
        aware += touching(VisualRanges(distractors=6).sample([seed], layout=layout).distractors, layout)
    assert blind > 0 and aware == 0  # protocol 1's spawn areas leave protocol 2's props uncovered
    assert VisualRanges(distractors=3).sample([5], layout=None) == VisualRanges(distractors=3).sample([5])


def test_distractors_add_pixels_of_their_own_and_change_no_other_pixel(views, states):
    p = VisualRanges(distractors=6).sample([2])
    assert len(p.distractors) == 6
    for x, y, r in keep_out():  # clear of every prop, goal and the robot's base
        assert all(math.hypot(d.pos[0] - x, d.pos[1] - y) > r for d in p.distractors)
    nominal = _render(views, VisualPerturbation(), states[0])
    with_them = _render(views, p, states[0])
    slots = {views.model.geom(slot_name(i)).id for i in range(MAX_DISTRACTORS)}
    shown = 0
    for cam in ("top", "side"):
        mask = np.isin(geom_per_pixel(views, cam), list(slots))
        shown += mask.sum()
        assert np.array_equal(with_them[cam][~mask], nominal[cam][~mask]), cam
    assert shown > 10
    geom = views.model.geom(slot_name(0))
    assert geom.contype[0] == 0 and geom.conaffinity[0] == 0


def test_the_envs_physics_is_the_same_under_every_perturbation():
    """Same seed and actions: identical simulator states, whatever the episode looks like."""
    p = VisualPerturbation(cameras={"top": CameraOffset((0.05, 0, 0), (0.01, 0, 0))}, light=LightChange(scale=1.3),
                           colours={"ball": (0.3, -0.3, 0.0)}, distractors=VisualRanges(distractors=8).sample([0]).distractors)
    runs = []
    for options in (None, {"visual": p}, {"visual": p.to_json()}):
        env = KitchenEnv("ball_transport")
        obs, _ = env.reset(seed=11, options=options)
        expert = ScriptedExpert(env.task, env.physics, env.layout)
        first = obs["pixels"]["top"]
        for _ in range(15):
            env.step(expert.act())
            expert.observe()
        runs.append((env.physics.data.qpos.copy(), first))
        env.close()
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][0], runs[2][0])
    assert not np.array_equal(runs[0][1], runs[1][1])
    assert np.array_equal(runs[1][1], runs[2][1])  # the JSON form is the same perturbation


def test_a_reset_without_the_option_renders_nominally_again():
    env = KitchenEnv("lid_opening")
    try:
        plain, _ = env.reset(seed=4)
        env.reset(seed=4, options={"visual": VisualRanges(camera_deg=5, light=0.4).sample([1])})
        again, _ = env.reset(seed=4)
    finally:
        env.close()
    for cam in C.CAMERAS:
        assert np.array_equal(plain["pixels"][cam], again["pixels"][cam])


def test_same_key_same_draw_and_factors_draw_independently():
    full = VisualRanges(camera_deg=3, camera_cm=2, light=0.3, colours=0.2, distractors=3)
    assert full.sample([7, 1]) == full.sample([7, 1])
    assert full.sample([7, 1]) != full.sample([7, 2])
    assert VisualRanges(colours=0.2).sample([7, 1]).colours == full.sample([7, 1]).colours
    assert VisualRanges(distractors=3).sample([7, 1]).distractors == full.sample([7, 1]).distractors
    assert VisualRanges().sample([7, 1]).nominal and VisualRanges().off and not full.off
    assert VisualPerturbation.from_json(full.sample([9]).to_json()) == full.sample([9])


def test_sizes_stay_within_their_ranges_and_exact_draws_take_the_full_size():
    r = VisualRanges(camera_deg=4, camera_cm=3, light=0.3, colours=0.2)
    for key in range(20):
        p = r.sample([key])
        for offset in p.cameras.values():
            assert np.linalg.norm(offset.rotation) <= math.radians(4) + 1e-12
            assert np.linalg.norm(offset.shift) <= 0.03 + 1e-12
        assert 0.7 <= p.light.scale <= 1.3
        assert all(abs(v) <= 0.2 for shift in p.colours.values() for v in shift)
    exact = r.sample([0], exact=True)
    assert all(np.linalg.norm(o.rotation) == pytest.approx(math.radians(4)) for o in exact.cameras.values())
    assert all(np.linalg.norm(o.shift) == pytest.approx(0.03) for o in exact.cameras.values())
    assert abs(exact.light.scale - 1) == pytest.approx(0.3)


@pytest.mark.parametrize("field, value", [("camera_deg", -1), ("camera_deg", 45), ("light", 1.0),
                                          ("colours", float("nan")), ("distractors", MAX_DISTRACTORS + 1)])
def test_out_of_range_factors_are_refused_naming_the_rule(field, value):
    with pytest.raises(ValueError, match=f"{field} must be from 0 to"):
        VisualRanges(**{field: value})
