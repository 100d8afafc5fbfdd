"""Simulator speed figures: physics steps/s, ms per render per camera, env steps/s (3 cameras)."""

from __future__ import annotations

import os
import platform
import time

from kitchen_sim import render  # noqa: F401  (chooses MUJOCO_GL first)

# isort: split

import mujoco
import numpy as np

from benchmarks.protocol.host import cpu_model
from kitchen_sim import constants as C
from kitchen_sim.env import KitchenEnv
from kitchen_sim.experts import ScriptedExpert


def machine() -> dict:
    """Platform, CPU count and model, and GL renderer ("unavailable" if none) of this machine."""
    info = {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "cpu_model": cpu_model()}
    try:
        info["gl_renderer"] = render.gl_info()["renderer"]
    except Exception:  # noqa: BLE001
        info["gl_renderer"] = "unavailable"
    return info


def measure_env(seconds: float = 3.0) -> dict:
    """Time the pieces of one env step on the lid_opening task, the whole step under its expert.

    Args:
        seconds: how long raw physics steps are timed; each camera's render takes a third of
            it, and whole env steps (expert episodes) twice it.
    """
    env = KitchenEnv("lid_opening")
    env.reset(seed=0)
    m, d = env.physics.model, env.physics.data
    n, t = 0, time.perf_counter()
    while time.perf_counter() - t < seconds:
        mujoco.mj_step(m, d)
        n += 1
    physics_rate = n / (time.perf_counter() - t)
    render_ms = {}
    for cam in C.CAMERAS:
        h, w = C.CAMERA_SHAPES[cam]
        env._renderer.render(d, cam, h, w)
        k, t = 0, time.perf_counter()
        while time.perf_counter() - t < seconds / 3:
            env._renderer.render(d, cam, h, w)
            k += 1
        render_ms[cam] = (time.perf_counter() - t) / k * 1e3
    obs_ms = []
    for _ in range(200):
        t = time.perf_counter()
        env.render_views()
        obs_ms.append((time.perf_counter() - t) * 1e3)
    steps, t = 0, time.perf_counter()
    seed = 0
    while time.perf_counter() - t < seconds * 2:
        env.reset(seed=seed)
        expert = ScriptedExpert(env.task, env.physics, env.layout)
        for _ in range(C.EPISODE_STEPS):
            env.step(expert.act())
            expert.observe()
            steps += 1
        seed += 1
    env_rate = steps / (time.perf_counter() - t)
    env.close()
    return {
        "physics_steps_per_s": round(physics_rate),
        "physics_timestep_s": m.opt.timestep,
        "substeps_per_control_step": env.physics.substeps,
        "render_ms_per_camera": {k: round(v, 3) for k, v in render_ms.items()},
        "three_camera_observation_ms": round(float(np.median(obs_ms)), 3),
        "env_steps_per_s_three_cameras": round(env_rate, 1),
    }
