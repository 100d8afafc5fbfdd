"""Observation conditions: a blanked view reaches the agent as zeros; a physical occluder changes
only the camera it stands in front of."""

from __future__ import annotations

import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.conditions import apply_condition, check_condition, condition_names
from kitchen_sim import KitchenEnv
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


@pytest.mark.parametrize("camera", C.CAMERAS)
def test_blanked_view_reaches_the_agent_as_zeros(env, clean, camera):
    try:
        options = apply_condition(env, f"blank_{camera}", SEED)
        obs, _ = env.reset(seed=SEED, options=options)
        obs2, *_ = env.step(C.HOME_ACTION)
    finally:
        env.pixel_filter = None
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


def test_blank_random_blanks_exactly_one_view_chosen_by_the_seed(env):
    chosen = []
    try:
        for seed in (SEED, SEED + 1, SEED + 2, SEED + 3):
            obs, _ = env.reset(seed=seed, options=apply_condition(env, "blank_random", seed))
            blank = [c for c, v in obs["pixels"].items() if not v.any()]
            assert len(blank) == 1
            obs, _ = env.reset(seed=seed, options=apply_condition(env, "blank_random", seed))
            assert [c for c, v in obs["pixels"].items() if not v.any()] == blank  # reproducible
            chosen += blank
    finally:
        env.pixel_filter = None
    assert set(chosen) <= set(C.CAMERAS)


@pytest.mark.parametrize("camera", ["top", "side"])
def test_physical_occluder_changes_only_its_camera(env, clean, camera):
    options = apply_condition(env, f"occluder_{camera}", SEED)
    assert options == {"occluder": camera} and env.pixel_filter is None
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
    try:
        obs, _ = env.reset(seed=SEED, options=apply_condition(env, "patch_side", SEED))
    finally:
        env.pixel_filter = None
    h, w = C.CAMERA_SHAPES["side"]
    assert (obs["pixels"]["side"][h // 2, w // 2] == 128).all()
    assert _differs(obs["pixels"]["top"], clean["top"]) < 1


def test_unknown_condition_lists_valid_names():
    with pytest.raises(ValueError) as exc:
        check_condition("fog")
    for name in condition_names():
        assert name in str(exc.value)
