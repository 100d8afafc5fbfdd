"""Run the scripted expert for one (task, seed) and record everything an episode file holds.

With `noise_std` > 0 the episode is a recovery demonstration (DART-style noise injection): the
env executes the expert's command plus Gaussian noise on the four arm joints (radians; never on
the gripper), the file records the expert's clean command as the action label, and the expert's
closed loop carries on from wherever the perturbed arm went. The noise is drawn from
`noise_rng(seed)`, so the episode stays a pure function of (task, seed, noise_std).
"""

from __future__ import annotations

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.dataset import Episode
from kitchen_sim.env import EnvPool
from kitchen_sim.experts import ScriptedExpert
from kitchen_sim.kinematics import UnreachableError

NOISE_STREAM = 13  # the noise generator of a recovery demo: default_rng([seed, NOISE_STREAM])
ARM_JOINTS = 4  # waist, shoulder, elbow, wrist_angle get noise; the gripper never does


def noise_rng(seed: int) -> np.random.Generator:
    """The generator of the recovery-demo noise of `seed` (a stream of its own, NOISE_STREAM)."""
    return np.random.default_rng([seed, NOISE_STREAM])


def executed_action(label: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """What the env is sent: the label plus `noise` on the arm joints, inside the joint limits."""
    out = np.array(label, dtype=np.float32)
    out[:ARM_JOINTS] += noise[:ARM_JOINTS]
    return np.clip(out, C.ACTION_LOW, C.ACTION_HIGH).astype(np.float32)


def record_episode(task: str, seed: int, render: bool = True,
                   envs: EnvPool | None = None, noise_std: float = 0.0) -> Episode:
    """The expert's episode for (task, seed): a pure function of its arguments.

    Args:
        render: record the camera images (False leaves them out, for expert work).
        envs: where to take the task's env from, to reuse it across episodes; None builds one
            for this episode and closes it.
        noise_std: std (rad) of the noise added to the executed arm targets; 0 records the
            nominal expert exactly as before (no noise is drawn).

    Returns:
        The episode; an expert that cannot plan a perturbed arm (inverse kinematics out of
        reach) ends it there, unsuccessful, with the reason in `Episode.error`. An episode the
        env ends early (unstable physics) is unsuccessful too.

    Raises:
        ValueError: `noise_std` is negative or not finite.
    """
    if noise_std < 0 or not np.isfinite(noise_std):
        raise ValueError(f"noise_std must be a finite number >= 0 (radians), got {noise_std}")
    if envs is None:
        with EnvPool() as own:
            return record_episode(task, seed, render, own, noise_std)
    env = envs.get(task)
    obs, info = env.reset(seed=seed)
    expert = ScriptedExpert(env.task, env.physics, env.layout)
    d = env.physics.data
    frames = {cam: [] for cam in C.CAMERAS}
    qpos_obs, actions, sim_qpos, sim_qvel, sim_time, phases = [], [], [], [], [], []
    rng = noise_rng(seed) if noise_std > 0 else None
    error = None
    for _ in range(C.EPISODE_STEPS):
        try:
            action = expert.act()
        except UnreachableError as exc:  # a perturbed arm the expert cannot plan from
            error = f"step {len(actions)}: {exc}"
            break
        for cam in C.CAMERAS:
            frames[cam].append(obs["pixels"][cam] if render else None)
        qpos_obs.append(obs["agent_pos"])
        sim_qpos.append(d.qpos.copy())
        sim_qvel.append(d.qvel.copy())
        sim_time.append(d.time)
        actions.append(action)
        phases.append(expert.phase)
        sent = action if rng is None else executed_action(action, rng.normal(0.0, noise_std, ARM_JOINTS))
        obs, _, terminated, truncated, info = env.step(sent)
        try:
            expert.observe()
        except UnreachableError as exc:
            error = f"step {len(actions)}: {exc}"
            break
        if terminated:
            break
    images = {cam: np.stack(frames[cam]) if render else np.zeros((0,)) for cam in C.CAMERAS}
    return Episode(task=task, seed=seed, images=images, qpos_obs=np.stack(qpos_obs),
                   action=np.stack(actions).astype(np.float32), sim_qpos=np.stack(sim_qpos),
                   sim_qvel=np.stack(sim_qvel), sim_time=np.array(sim_time),
                   success=error is None and bool(info["is_success"]) and len(actions) == C.EPISODE_STEPS,
                   stages=info["stages"], phases=phases, noise_std=float(noise_std), error=error)
