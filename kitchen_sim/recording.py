"""Run the scripted expert for one (task, seed) and record everything an episode file holds."""

from __future__ import annotations

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.dataset import Episode
from kitchen_sim.env import EnvPool
from kitchen_sim.experts import ScriptedExpert


def record_episode(task: str, seed: int, render: bool = True,
                   envs: EnvPool | None = None) -> Episode:
    """The expert's episode for (task, seed): a pure function of its arguments.

    Args:
        render: record the camera images (False leaves them out, for expert work).
        envs: where to take the task's env from, to reuse it across episodes; None builds one
            for this episode and closes it.
    """
    if envs is None:
        with EnvPool() as own:
            return record_episode(task, seed, render, own)
    env = envs.get(task)
    obs, info = env.reset(seed=seed)
    expert = ScriptedExpert(env.task, env.physics, env.layout)
    d = env.physics.data
    frames = {cam: [] for cam in C.CAMERAS}
    qpos_obs, actions, sim_qpos, sim_qvel, sim_time, phases = [], [], [], [], [], []
    for _ in range(C.EPISODE_STEPS):
        for cam in C.CAMERAS:
            frames[cam].append(obs["pixels"][cam] if render else None)
        qpos_obs.append(obs["agent_pos"])
        sim_qpos.append(d.qpos.copy())
        sim_qvel.append(d.qvel.copy())
        sim_time.append(d.time)
        action = expert.act()
        actions.append(action)
        phases.append(expert.phase)
        obs, _, terminated, truncated, info = env.step(action)
        expert.observe()
        if terminated:
            break
    images = {cam: np.stack(frames[cam]) if render else np.zeros((0,)) for cam in C.CAMERAS}
    return Episode(task=task, seed=seed, images=images, qpos_obs=np.stack(qpos_obs),
                   action=np.stack(actions).astype(np.float32), sim_qpos=np.stack(sim_qpos),
                   sim_qvel=np.stack(sim_qvel), sim_time=np.array(sim_time),
                   success=bool(info["is_success"]) and len(actions) == C.EPISODE_STEPS,
                   stages=info["stages"], phases=phases)
