"""`gymnasium.make_vec(..., vectorization_mode="async")`: every sub-env in a process of its own,
with a renderer of its own (made on its first render), stepping like a single env of its seed;
a child forked from a process that rendered with EGL refuses to render instead of hanging."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (registers the ids; selects MUJOCO_GL, which the workers inherit)
from kitchen_sim import KitchenEnv, gym_id
from kitchen_sim import constants as C

SEEDS = [7, 8]
STEPS = 3


def _actions() -> np.ndarray:
    """(STEPS, 2, 5) joint targets: the home pose, nudged differently for each sub-env."""
    rng = np.random.default_rng(0)
    home = (C.ACTION_LOW + C.ACTION_HIGH) / 2
    return (home + rng.uniform(-0.1, 0.1, (STEPS, len(SEEDS), len(C.ACTION_NAMES)))).astype(np.float32)


# this process has rendered before (other tests): it may only spawn, or fork from a fresh server
@pytest.mark.parametrize("context", ["spawn", "forkserver"])
def test_two_async_envs_reset_and_step_as_single_envs_of_their_seeds(context):
    envs = gym.make_vec(gym_id("lid_opening"), num_envs=len(SEEDS), vectorization_mode="async",
                        vector_kwargs={"context": context})
    try:
        assert isinstance(envs, gym.vector.AsyncVectorEnv)
        first, _ = envs.reset(seed=SEEDS)
        for cam in C.CAMERAS:
            assert first["pixels"][cam].shape == (len(SEEDS), *C.CAMERA_SHAPES[cam], 3)
            assert first["pixels"][cam].dtype == np.uint8
        assert first["agent_pos"].shape == (len(SEEDS), len(C.ACTION_NAMES))
        steps = [envs.step(a) for a in _actions()]
    finally:
        envs.close()
    obs, reward, terminated, truncated, info = steps[-1]
    assert reward.shape == terminated.shape == truncated.shape == (len(SEEDS),)
    assert not terminated.any() and not truncated.any() and list(info["step"]) == [STEPS] * len(SEEDS)
    assert not np.array_equal(first["pixels"]["top"][0], first["pixels"]["top"][1]), "other seed, other layout"

    for i, seed in enumerate(SEEDS):
        env = KitchenEnv("lid_opening")
        try:
            alone, _ = env.reset(seed=seed)
            for a in _actions():
                alone, *_ = env.step(a[i])
        finally:
            env.close()
        assert np.array_equal(alone["agent_pos"], obs["agent_pos"][i])  # physics: bit for bit
        for cam in C.CAMERAS:  # Mesa may differ by a grey level between processes
            diff = np.abs(alone["pixels"][cam].astype(int) - obs["pixels"][cam][i].astype(int))
            assert diff.max() <= 1, cam


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120)


def test_the_default_context_works_in_a_process_that_has_not_rendered():
    done = _python("""
        import gymnasium as gym
        import kitchen_sim
        envs = gym.make_vec("KitchenSim/LidOpening-v0", num_envs=2, vectorization_mode="async")
        obs, _ = envs.reset(seed=[7, 8])
        obs, *_ = envs.step(envs.action_space.sample())
        envs.close()
        print(obs["pixels"]["side"].shape, obs["agent_pos"].shape)
    """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[-2] == "(2, 48, 64, 3) (2, 5)"


@pytest.mark.skipif(kitchen_sim.render.BACKEND != "egl", reason="EGL's state is what a fork cannot reuse")
def test_a_child_forked_after_an_egl_render_is_an_error_naming_the_fix_not_a_hang():
    done = _python("""
        import gymnasium as gym
        import kitchen_sim
        kitchen_sim.KitchenEnv("lid_opening").reset(seed=0)  # renders: EGL is initialised here
        envs = gym.make_vec("KitchenSim/LidOpening-v0", num_envs=2, vectorization_mode="async",
                            vector_kwargs={"context": "fork"})
        envs.reset(seed=[7, 8])
    """)
    assert done.returncode != 0
    assert "RenderBackendError" in done.stderr and '{"context": "spawn"}' in done.stderr
