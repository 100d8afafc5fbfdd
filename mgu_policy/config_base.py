"""What every model's config shares: its inputs, its augmentation, their checks, and JSON.

:class:`PolicyConfig` holds the fields both model kinds have, written and checked once: the
cameras and their image sizes, the action and the tasks (what a dataset fixes), and the training
batches' augmentation (:mod:`mgu_policy.training.augment`). ``MGUConfig`` and ``ACTConfig``
extend it with their own architecture and training settings.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

from mgu_policy.files import atomic_write

DEFAULT_CAMERAS = ("top", "side", "hand")
DEFAULT_IMAGE_SHAPES = {"top": (48, 48), "side": (48, 64), "hand": (48, 64)}
DEFAULT_TASKS = ("lid_opening", "pan_transport", "ball_transport", "lid_closing", "lid_transport")
LRSchedule = Literal["constant", "cosine"]
ActionNormalisation = Literal["global", "within_task", "raw"]
Encoder = Literal["paper", "coords", "keypoints"]

# config fields renamed since checkpoints were written: old name -> new, read on load
RENAMED = {"action_noise_std": "target_noise_std", "aug_crop_max_px": "crop_max_px",
           "aug_brightness_range": "brightness_range", "aug_occlusion_prob": "occlusion_prob",
           "aug_action_noise_std": "target_noise_std"}


@dataclass
class PolicyConfig:
    """The inputs and the augmentation of a policy, shared by every model kind.

    - Inputs: ``camera_names`` and ``image_shapes`` ((H, W) per camera), ``action_dim``,
      ``num_tasks`` and ``task_names`` (the one-hot order); a dataset fixes them
      (:func:`mgu_policy.variants.make_config`).
    - Augmentation of training batches (:func:`mgu_policy.training.augment.augment_batch`):
      a symmetric crop of 0..``crop_max_px`` (3) px from each side, resized back; a brightness
      factor uniform in ``brightness_range`` (0.8, 1.2); with probability ``occlusion_prob``
      (0.2) one view blanked; Gaussian noise of std ``target_noise_std`` (0.01, normalised
      units) on the target actions (not the demonstrations' recovery noise, which a dataset
      records as its ``action_noise_std``); a random shift of up to ``shift_max_px`` px (0: off).
    """

    camera_names: tuple[str, ...] = DEFAULT_CAMERAS
    image_shapes: dict[str, tuple[int, int]] = field(default_factory=lambda: dict(DEFAULT_IMAGE_SHAPES))
    action_dim: int = 5
    num_tasks: int = 5
    task_names: tuple[str, ...] = DEFAULT_TASKS

    crop_max_px: int = 3
    brightness_range: tuple[float, float] = (0.8, 1.2)
    occlusion_prob: float = 0.2
    target_noise_std: float = 0.01
    shift_max_px: int = 0

    def check_shared(self, min_side: int, why: str) -> None:
        """Normalise the shared fields (tuples) and check them; ``min_side`` is the smallest
        image side the model takes (``why`` says why, for the message).

        Raises:
            ValueError: naming the field, the rule and the value.
        """
        self.camera_names = tuple(self.camera_names)
        self.task_names = tuple(self.task_names)
        self.brightness_range = tuple(float(b) for b in self.brightness_range)
        self.image_shapes = {k: tuple(int(x) for x in v) for k, v in self.image_shapes.items()}
        check_finite(self)
        check(len(self.camera_names) >= 1, f"camera_names must be non-empty, got {self.camera_names}")
        check(len(set(self.camera_names)) == len(self.camera_names),
              f"camera_names must be unique, got {self.camera_names}")
        check(set(self.image_shapes) == set(self.camera_names),
              f"image_shapes must have one (H, W) per camera {list(self.camera_names)}, "
              f"got keys {list(self.image_shapes)}")
        for cam, shape in self.image_shapes.items():
            check(len(shape) == 2 and min(shape) >= min_side,
                  f"image_shapes[{cam!r}] must be (H, W) with both >= {min_side} ({why}), got {shape}")
        check(self.task_names and len(self.task_names) == self.num_tasks,
              f"task_names must list num_tasks={self.num_tasks} names, got {self.task_names}")
        for name in ("action_dim", "num_tasks"):
            check(getattr(self, name) >= 1, f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("crop_max_px", "target_noise_std", "shift_max_px"):
            check(getattr(self, name) >= 0, f"{name} must be >= 0, got {getattr(self, name)}")
        check(0.0 <= self.occlusion_prob <= 1.0, f"occlusion_prob must be in [0, 1], got {self.occlusion_prob}")
        lo, hi = self.brightness_range
        check(0 < lo <= hi <= 2, f"brightness_range must be (lo, hi) with 0 < lo <= hi <= 2, got {(lo, hi)}")
        smallest = min(min(s) for s in self.image_shapes.values())
        check(2 * self.shift_max_px < smallest // 2,
              f"shift_max_px must move less than a quarter of the smallest side ({smallest}), got {self.shift_max_px}")
        check(2 * self.crop_max_px < smallest // 2,
              f"crop_max_px must trim less than a quarter of the smallest side ({smallest}), got {self.crop_max_px}")


def check(ok: Any, message: str) -> None:
    """A ValueError with `message` unless `ok`."""
    if not ok:
        raise ValueError(message)


def check_finite(config: Any) -> None:
    """Every number of a config (its float fields, and the numbers inside its list fields) is finite.

    Raises:
        ValueError: naming the field and the value (NaN or infinity, e.g. ``lr=1e309``).
    """
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        items = value if isinstance(value, (tuple, list)) else [value]
        for item in items:
            if isinstance(item, float) and not math.isfinite(item):
                raise ValueError(f"{f.name} must be a finite number, got {value!r}; give a finite value "
                                 f"(--set {f.name}=...)")


def check_lr_schedule(config: Any) -> None:
    """The learning-rate fields of every config: ``lr_schedule``, ``warmup_steps``, ``lr_final_fraction``.

    Raises:
        ValueError: stating the rule and the value received.
    """
    check(config.lr_schedule in get_args(LRSchedule),
          f"lr_schedule must be one of {get_args(LRSchedule)}, got {config.lr_schedule!r}")
    check(config.warmup_steps >= 0, f"warmup_steps must be >= 0, got {config.warmup_steps}")
    check(0.0 <= config.lr_final_fraction <= 1.0,
          f"lr_final_fraction must be in [0, 1], got {config.lr_final_fraction}")


def check_action_normalisation(config: Any) -> None:
    """``action_normalisation`` of every config (see :func:`mgu_policy.training.data.action_stats`).

    Raises:
        ValueError: stating the values allowed and the value received.
    """
    check(config.action_normalisation in get_args(ActionNormalisation),
          f"action_normalisation must be one of {get_args(ActionNormalisation)}, "
          f"got {config.action_normalisation!r}")


def renamed_fields(data: dict[str, Any]) -> dict[str, Any]:
    """A config dict with the fields renamed since it was written (`RENAMED`) under their names now."""
    out = dict(data)
    for old, new in RENAMED.items():
        if old in out and new not in out:
            out[new] = out.pop(old)
    return out


def config_to_dict(config: Any) -> dict[str, Any]:
    """A JSON-ready dict of any dataclass config (tuples become lists)."""
    return json.loads(json.dumps(dataclasses.asdict(config)))


def save_config(config: Any, path: str | os.PathLike) -> None:
    """Write ``config`` as indented JSON, atomically (temporary file then rename)."""
    atomic_write(path, lambda f: f.write(json.dumps(config_to_dict(config), indent=2) + "\n"))
