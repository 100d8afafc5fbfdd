"""A small dataset in the exact episode-file format that passes `mgu validate`, written in a second."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.dataset import Episode, episode_path, sha256, write_episode, write_manifest

# (task, seed, split, steps): two tasks, different lengths, one val episode each
EPISODES = (("lid_opening", 1, "train", 6), ("lid_opening", 2, "val", 4), ("lid_opening", 3, "train", 5),
            ("ball_transport", 200001, "train", 7), ("ball_transport", 200002, "val", 3))


def smooth_frames(seed: int, steps: int, height: int, width: int) -> np.ndarray:
    """Gradients with a bright square that moves: pictures a video codec can keep."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:height, 0:width]
    base = np.stack([xx * 3 + rng.integers(0, 60), yy * 4 + rng.integers(0, 60), (xx + yy) * 2], axis=-1)
    frames = np.repeat(base[None], steps, axis=0).astype(np.int64)
    for t in range(steps):
        r, c = 4 + 3 * t, 6 + 2 * t
        frames[t, r:r + 8, c:c + 8] = 250
    return np.clip(frames, 0, 255).astype(np.uint8)


def fake_episode(task: str, seed: int, steps: int) -> Episode:
    rng = np.random.default_rng(seed)
    action = rng.uniform(C.ACTION_LOW, C.ACTION_HIGH, size=(steps, 5)).astype(np.float32)
    qpos = (action + rng.normal(0, 0.01, size=action.shape)).astype(np.float32)  # measured != commanded
    images = {cam: smooth_frames(seed * 7 + k, steps, *C.CAMERA_SHAPES[cam]) for k, cam in enumerate(C.CAMERAS)}
    return Episode(task=task, seed=seed, images=images, qpos_obs=qpos, action=action,
                   sim_qpos=np.zeros((steps, 9)), sim_qvel=np.zeros((steps, 8)), sim_time=np.arange(steps) * 0.1,
                   success=True, stages={"placed": True}, phases=["reach"] * steps)


def write_small_dataset(root: Path) -> Path:
    """EPISODES under `root` with their manifest; returns `root`."""
    entries = []
    for task, seed, split, steps in EPISODES:
        path = write_episode(root, fake_episode(task, seed, steps))
        entries.append({"file": episode_path(task, seed), "sha256": sha256(path), "task": task, "seed": seed,
                        "split": split, "length": steps})
    write_manifest(root, entries)
    return root
