"""Observation conditions: a blanked view reaches the agent as zeros; a physical occluder changes
only the camera it stands in front of; a condition wraps the env for one rollout and leaves the
env itself as it was."""

from __future__ import annotations

import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.protocol.conditions import (
    NOISE_STD,
    SensorNoise,
    check_condition,
    condition_names,
    with_condition,
)
from benchmarks.protocol.rollout import run_rollout
from kitchen_sim import KitchenEnv, tile_views
from kitchen_sim import constants as C

SEED = 1_000_003


@pytest.fixture(scope="module")
def env():
    e = KitchenEnv("lid_opening")
    yield e
    e.close()


@pytest.fixture(scope="module")
def clean(env):
    obs, _ = env.reset(seed=SEED)
    return obs["pixels"]


def _differs(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a.astype(int) - b).mean())


def _same(views: dict, others: dict) -> bool:
    return all(np.array_equal(views[c], others[c]) for c in C.CAMERAS)


class _Watcher:
    """An agent that holds the arm at home and keeps every image it is given."""

    def __init__(self):
        self.seen = []

    def begin(self, env):
        self.env = env

    def act(self, obs):
        self.seen.append(obs["pixels"])
        return C.HOME_ACTION

    def after_step(self):
        pass

    def telemetry(self):
        return {}


@pytest.mark.parametrize("camera", C.CAMERAS)
def test_blanked_view_reaches_the_agent_as_zeros(env, clean, camera):
    seen, options = with_condition(env, f"blank_{camera}", SEED)
    obs, _ = seen.reset(seed=SEED, options=options)
    obs2, *_ = seen.step(C.HOME_ACTION)
    for o in (obs, obs2):
        for cam, image in o["pixels"].items():
            assert image.shape == (*C.CAMERA_SHAPES[cam], 3) and image.dtype == np.uint8
            if cam == camera:
                assert not image.any()
            else:
                assert image.std() > 5
    for cam in C.CAMERAS:
        if cam != camera:
            assert _differs(obs["pixels"][cam], clean[cam]) < 1
    assert env.render_views()[camera].std() > 5  # the env itself still sees


def test_blank_random_blanks_exactly_one_view_chosen_by_the_seed(env):
    chosen = []
    for seed in (SEED, SEED + 1, SEED + 2, SEED + 3):
        obs, _ = with_condition(env, "blank_random", seed)[0].reset(seed=seed)
        blank = [c for c, v in obs["pixels"].items() if not v.any()]
        assert blank == [C.CAMERAS[np.random.default_rng([seed, 7]).integers(len(C.CAMERAS))]]
        obs, _ = with_condition(env, "blank_random", seed)[0].reset(seed=seed)
        assert [c for c, v in obs["pixels"].items() if not v.any()] == blank  # reproducible
        chosen += blank
    assert set(chosen) <= set(C.CAMERAS)


def test_noise_is_drawn_from_the_rollout_seed_in_camera_order_every_step(env, clean):
    seen, options = with_condition(env, "noise", SEED)
    assert isinstance(seen, SensorNoise) and options == {}
    rng = np.random.default_rng([SEED, 11])

    def noisy(views):
        return {c: np.clip(v + rng.normal(0, NOISE_STD, v.shape), 0, 255).astype(np.uint8)
                for c, v in views.items()}

    obs, _ = seen.reset(seed=SEED)
    assert _same(obs["pixels"], noisy(clean))
    step, *_ = seen.step(C.HOME_ACTION)
    assert _same(step["pixels"], noisy(env.render_views()))  # drawn on; the env renders clean views
    assert _same(seen.reset(seed=SEED)[0]["pixels"], obs["pixels"])  # a reset starts afresh
    other = with_condition(env, "noise", SEED)[0]  # another model's rollout: the same noise
    assert _same(other.reset(seed=SEED)[0]["pixels"], obs["pixels"])


@pytest.mark.parametrize("camera", ["top", "side"])
def test_physical_occluder_changes_only_its_camera(env, clean, camera):
    seen, options = with_condition(env, f"occluder_{camera}", SEED)
    assert options == {"occluder": camera} and seen is env  # in the scene, not a filter
    obs, _ = env.reset(seed=SEED, options=options)
    for cam in C.CAMERAS:
        diff = _differs(obs["pixels"][cam], clean[cam])
        if cam == camera:
            assert diff > 5, f"the occluder is not visible in {cam}"
        else:
            assert diff < 1, f"the {camera} occluder shows in {cam}"
    obs, _ = env.reset(seed=SEED)  # the next plain reset puts it away
    assert _differs(obs["pixels"][camera], clean[camera]) < 1


def test_occluder_cannot_stand_in_front_of_the_moving_hand_camera(env):
    with pytest.raises(ValueError, match="fixed camera"):
        env.reset(seed=SEED, options={"occluder": "hand"})


def test_patch_changes_only_its_camera_centre(env, clean):
    seen, options = with_condition(env, "patch_side", SEED)
    obs, _ = seen.reset(seed=SEED, options=options)
    h, w = C.CAMERA_SHAPES["side"]
    assert (obs["pixels"]["side"][h // 2, w // 2] == 128).all()
    assert _differs(obs["pixels"]["top"], clean["top"]) < 1


def test_the_agent_gets_the_wrapped_views_and_the_reused_env_stays_unfiltered(env, clean):
    watcher = _Watcher()
    result = run_rollout(watcher, env, SEED, "blank_side", record_frames=True)
    assert watcher.env is env  # the agent begins with the env itself (the expert reads its state)
    assert len(watcher.seen) == result["steps"] == C.EPISODE_STEPS
    assert all(not views["side"].any() and views["top"].std() > 5 for views in watcher.seen)
    assert all(a is b for a, b in zip(result["frames"], watcher.seen, strict=True))  # the video
    assert env.render_views()["side"].std() > 5  # the env itself is unfiltered

    after = _Watcher()  # the next rollout on the same env, without a condition
    run_rollout(after, env, SEED, "none")
    assert all(views["side"].std() > 5 for views in after.seen)
    assert all(_differs(after.seen[0][c], clean[c]) < 1 for c in C.CAMERAS)


def test_render_of_a_wrapped_env_shows_what_the_agent_got():
    with KitchenEnv("lid_opening", render_mode="rgb_array") as base:
        seen, options = with_condition(base, "blank_hand", SEED)
        obs, _ = seen.reset(seed=SEED, options=options)
        assert np.array_equal(seen.render(), tile_views(obs["pixels"]))
        obs, *_ = seen.step(C.HOME_ACTION)
        assert np.array_equal(seen.render(), tile_views(obs["pixels"]))
        assert base.render().any() and not np.array_equal(base.render(), seen.render())


def test_unknown_condition_or_camera_lists_valid_names(env):
    with pytest.raises(ValueError) as exc:
        check_condition("fog")
    for name in condition_names():
        assert name in str(exc.value)
    from benchmarks.protocol.conditions import BlankView

    with pytest.raises(ValueError, match="valid cameras: top, side, hand"):
        BlankView(env, "wrist")
