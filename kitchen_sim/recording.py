"""Run the scripted expert for one (task, seed) and record everything an episode file holds.

With `noise_std` > 0 the episode is a recovery demonstration (DART-style noise injection): the
env executes the expert's command plus Gaussian noise on the four arm joints (radians; never on
the gripper), the file records the expert's clean command as the action label, and the expert's
closed loop carries on from wherever the perturbed arm went. The noise is white (a fresh draw
every control step) or, with `noise_corr_steps` > 0, an AR(1) process of the same stationary std
whose correlation decays by 1/e over that many steps: the arm then stays off for a while, as a
drifting policy's does, instead of jittering about the expert's path. The noise is drawn from
`noise_rng(seed)`, so the episode stays a pure function of (task, seed, noise_std, noise_corr_steps).
With `grasp_miss_rate` > 0 some episodes also have their first grasp pushed off the object
(`kitchen_sim.grasp_miss`), the executed command only, so that they show the expert's re-grasp.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.dataset import Episode
from kitchen_sim.env import EnvPool
from kitchen_sim.experts import ScriptedExpert
from kitchen_sim.grasp_miss import MissSchedule, miss_offset
from kitchen_sim.kinematics import UnreachableError, inverse_pointing_down
from kitchen_sim.recording_settings import RecordingSettings

NOISE_STREAM = 13  # the noise generator of a recovery demo: default_rng([seed, NOISE_STREAM])
ARM_JOINTS = 4  # waist, shoulder, elbow, wrist_angle get noise; the gripper never does


def noise_rng(seed: int) -> np.random.Generator:
    """The generator of the recovery-demo noise of `seed` (a stream of its own, NOISE_STREAM)."""
    return np.random.default_rng([seed, NOISE_STREAM])


def arm_noise(rng: np.random.Generator, std: float, corr_steps: float = 0.0) -> Iterator[np.ndarray]:
    """The noise on the arm joints, one (ARM_JOINTS,) draw per control step, std `std` (rad).

    `corr_steps` 0: white, each draw N(0, std) (the draws of the first recovery demos, unchanged).
    Otherwise AR(1): z_0 = e_0, z_t = rho z_{t-1} + sqrt(1 - rho^2) e_t with rho = exp(-1 / corr_steps)
    and e_t ~ N(0, std), so every z_t has std `std`.
    """
    rho = math.exp(-1.0 / corr_steps) if corr_steps > 0 else 0.0
    z = rng.normal(0.0, std, ARM_JOINTS)
    while True:
        yield z
        e = rng.normal(0.0, std, ARM_JOINTS)
        z = e if rho == 0.0 else rho * z + math.sqrt(1.0 - rho * rho) * e


def executed_action(label: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """What the env is sent: the label plus `noise` on the arm joints, inside the joint limits."""
    out = np.array(label, dtype=np.float32)
    out[:ARM_JOINTS] += noise[:ARM_JOINTS]
    return np.clip(out, C.ACTION_LOW, C.ACTION_HIGH).astype(np.float32)


def missed_action(label: np.ndarray, tool: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """The label's arm joints re-aimed at tool point `tool` + `offset` (gripper down), its gripper kept.

    Raises:
        UnreachableError: the offset point is out of the arm's reach.
    """
    if not offset.any():
        return label
    out = np.array([*inverse_pointing_down(tool + offset), label[ARM_JOINTS]], dtype=np.float32)
    return np.clip(out, C.ACTION_LOW, C.ACTION_HIGH).astype(np.float32)


def record_episode(task: str, seed: int, render: bool = True, envs: EnvPool | None = None,
                   noise_std: float = 0.0, noise_corr_steps: float = 0.0, layout_spread: float = 1.0,
                   image_scale: float = 1.0, grasp_miss_rate: float = 0.0, protocol: int = 1) -> Episode:
    """The expert's episode for (task, seed): a pure function of its arguments.

    Args:
        render: record the camera images (False leaves them out, for expert work).
        envs: where to take the task's env from, to reuse it across episodes; None builds one
            for this episode and closes it.
        noise_std: std (rad) of the noise added to the executed arm targets; 0 records the
            nominal expert exactly as before (no noise is drawn).
        noise_corr_steps: 0 for white noise, else its correlation time in control steps
            (`arm_noise`).
        layout_spread: the objects' position range in units of the benchmark's
            (`kitchen_sim.layout.sample_layout`); 1 records the benchmark's layouts exactly.
        image_scale: the images' size in units of the benchmark's (`kitchen_sim.image_scale`);
            the physics, and so the actions, do not depend on it.
        grasp_miss_rate: the chance that this seed's first grasp is pushed off the object
            (`kitchen_sim.grasp_miss.miss_offset`); 0 records every episode exactly as before.
        protocol: which starting layouts (`kitchen_sim.protocols`); 1 records protocol 1's exactly.

    Returns:
        The episode; an expert that cannot plan a perturbed arm (inverse kinematics out of
        reach) ends it there, unsuccessful, with the reason in `Episode.error`. An episode the
        env ends early (unstable physics) is unsuccessful too.

    Raises:
        ValueError: `noise_std` or `noise_corr_steps` is negative or not finite, or
            `grasp_miss_rate` is outside [0, 1].
    """
    # Long: the docstring states what the episode is a function of; the body is one control loop.
    RecordingSettings(noise_std, noise_corr_steps, layout_spread, image_scale, grasp_miss_rate, protocol)  # checks each
    if envs is None:
        with EnvPool() as own:
            return record_episode(task, seed, render, own, noise_std, noise_corr_steps, layout_spread, image_scale,
                                  grasp_miss_rate, protocol)
    env = envs.get(task, image_scale, protocol)
    obs, info = env.reset(seed=seed, options={"layout_spread": layout_spread} if layout_spread != 1.0 else None)
    expert = ScriptedExpert(env.task, env.physics, env.layout)
    d = env.physics.data
    frames = {cam: [] for cam in C.CAMERAS}
    qpos_obs, actions, sim_qpos, sim_qvel, sim_time, phases = [], [], [], [], [], []
    noise = arm_noise(noise_rng(seed), noise_std, noise_corr_steps) if noise_std > 0 else None
    offset = miss_offset(seed, grasp_miss_rate)
    schedule = MissSchedule() if offset is not None else None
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
        sent = action
        if schedule is not None:
            try:
                sent = missed_action(action, expert.command_tool, offset * schedule.weight(expert.phase))
            except UnreachableError as exc:  # the offset tool point out of reach: no such episode
                error = f"step {len(actions)}: {exc}"
                break
        if noise is not None:
            sent = executed_action(sent, next(noise))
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
                   stages=info["stages"], phases=phases, noise_std=float(noise_std),
                   noise_corr_steps=float(noise_corr_steps) if noise_std > 0 else 0.0,
                   layout_spread=float(layout_spread), image_scale=env.image_scale,
                   grasp_miss_rate=float(grasp_miss_rate),
                   grasp_miss_offset=None if offset is None else [float(v) for v in offset], error=error,
                   protocol=env.protocol)
