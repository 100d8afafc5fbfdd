"""A tiny synthetic dataset in the exact episode-file format, and small test configs."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np
import torch

from mgu_policy.variants import make_config

TASKS = ("lid_opening", "pan_transport", "ball_transport", "lid_closing", "lid_transport")
ACTION_NAMES = ("waist", "shoulder", "elbow", "wrist_angle", "finger")
SMALL_SHAPES = {"top": (16, 16), "side": (16, 20), "hand": (16, 20)}
REAL_SHAPES = {"top": (48, 48), "side": (48, 64), "hand": (48, 64)}
SMALL_ARCH = {"encoder_channels": (4, 8, 8), "encoder_fc": (32, 16), "gate_hidden": 16,
              "gru_hidden": 16, "head_hidden": 16, "batch_size": 4, "crop_max_px": 1}


def synthetic_episode(task_index: int, seed: int, steps: int,
                      shapes: dict[str, tuple[int, int]]) -> tuple[dict, np.ndarray]:
    """Images with a blob whose position encodes the arm's progress; smooth actions."""
    rng = np.random.default_rng(seed)
    phase = np.linspace(0.0, 1.0, steps)
    offset = rng.uniform(-0.1, 0.1, size=5)
    action = np.stack([np.sin(np.pi * phase * (k + 1) / 3 + task_index) + offset[k]
                       for k in range(5)], axis=1).astype(np.float32)
    action[:, 4] = 0.01 + 0.02 * (phase > 0.5)
    images = {}
    for cam, (h, w) in shapes.items():
        frames = rng.integers(0, 30, size=(steps, h, w, 3), dtype=np.uint8)
        for t in range(steps):
            r = int(phase[t] * (h - 4))
            c = int((task_index + 1) / (len(TASKS) + 1) * (w - 4))
            frames[t, r:r + 4, c:c + 4] = 255
        images[cam] = frames
    return images, action


def write_dataset(root: Path, *, steps: int = 12, train_per_task: int = 3, val_per_task: int = 1,
                  shapes: dict[str, tuple[int, int]] | None = None, tasks=TASKS,
                  lengths: dict[int, int] | None = None) -> Path:
    """Write episode HDF5 files + manifest.json per docs/dataset_format.md.

    ``lengths`` maps an episode seed to a length other than ``steps``.
    """
    shapes = shapes or SMALL_SHAPES
    cameras = {cam: {"height": h, "width": w, "fovy": 42.5} for cam, (h, w) in shapes.items()}
    root.mkdir(parents=True, exist_ok=True)
    episodes = []
    for task_index, task in enumerate(tasks):
        for k in range(train_per_task + val_per_task):
            seed = 100 * task_index + k
            length = (lengths or {}).get(seed, steps)
            images, action = synthetic_episode(task_index, seed, length, shapes)
            rel = f"{task}/episode_{seed:06d}.hdf5"
            path = root / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            with h5py.File(path, "w") as f:
                for cam, frames in images.items():
                    f.create_dataset(f"observations/images/{cam}", data=frames,
                                     compression="gzip")
                f["observations/qpos"] = action
                f["action"] = action
                f["sim/qpos"] = np.zeros((length, 12))
                f["sim/qvel"] = np.zeros((length, 11))
                f["sim/time"] = np.arange(length) * 0.1
                f.attrs.update({
                    "schema_version": 1, "task": task, "task_index": task_index,
                    "task_names": json.dumps(list(tasks)), "seed": seed, "success": True,
                    "stages": json.dumps({"grasped": True}), "control_period": 0.1,
                    "cameras": json.dumps(cameras), "action_names": json.dumps(ACTION_NAMES),
                    "action_low": -np.ones(5), "action_high": np.ones(5),
                    "versions": json.dumps({"package": "test"}),
                })
            episodes.append({"file": rel, "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
                             "task": task, "seed": seed, "length": length,
                             "split": "train" if k < train_per_task else "val"})
    manifest = {"schema_version": 1, "task_names": list(tasks), "cameras": cameras,
                "action_names": list(ACTION_NAMES), "episodes": episodes}
    (root / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return root


def small_config(variant: str, meta, **overrides):
    """A variant's config with small layers for fast tests."""
    spec = {**SMALL_ARCH, **overrides}
    if variant == "act":
        return make_config(variant, meta, **overrides)
    return make_config(variant, meta, **spec)


def random_batch(b=3, t=6, layout=True):
    """A batch of `b` random sequences of `t` steps at the benchmark's image sizes (with layout targets)."""
    g = torch.Generator().manual_seed(0)
    batch = {"images": {cam: torch.randint(0, 256, (b, t, 48, w, 3), generator=g, dtype=torch.uint8)
                        for cam, w in (("top", 48), ("side", 64), ("hand", 64))},
             "task": torch.tensor([0, 1, 2])[:b], "action": torch.randn(b, t, 5, generator=g),
             "mask": torch.ones(b, t, dtype=torch.bool)}
    if layout:
        batch["layout"] = torch.randn(b, t, 14, generator=g)
    return batch
