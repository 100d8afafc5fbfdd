"""Training-batch augmentations of Section IV-C, every draw from one torch.Generator."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F

from mgu_policy.policy import Batch


@dataclass(frozen=True)
class AugmentParams:
    """The augmentation settings; 0 (or a (1, 1) range) switches one off."""

    crop_max_px: int = 0
    brightness_range: tuple[float, float] = (1.0, 1.0)
    occlusion_prob: float = 0.0
    action_noise_std: float = 0.0

    @classmethod
    def from_config(cls, config: Any) -> AugmentParams:
        """Read the same-named fields of a model config; a field it lacks stays off."""
        return cls(**{name: getattr(config, name) for name in cls.__dataclass_fields__
                      if hasattr(config, name)})


def _rand(shape: tuple[int, ...], generator: torch.Generator) -> torch.Tensor:
    return torch.rand(shape, generator=generator)


def symmetric_crop(
    images: torch.Tensor, max_px: int, generator: torch.Generator
) -> torch.Tensor:
    """Trim k_v rows from top and bottom and k_h columns from left and right, resize back.

    k_v, k_h are drawn uniformly in 0..max_px per sequence (the same for all its frames);
    the resize is bilinear. Implemented as a centred zoom with ``grid_sample``, which equals
    cropping then resizing with ``align_corners=False``.

    Args:
        images: uint8 ``(B, T, H, W, 3)``.
        max_px: largest trim per side.
        generator: source of the draws.

    Returns:
        uint8 ``(B, T, H, W, 3)``.
    """
    b, t, h, w, _ = images.shape
    trims = torch.randint(0, max_px + 1, (b, 2), generator=generator).float()  # (B, [k_v, k_h])
    theta = torch.zeros(b, 2, 3)
    theta[:, 0, 0] = (w - 2 * trims[:, 1]) / w
    theta[:, 1, 1] = (h - 2 * trims[:, 0]) / h
    theta = theta.repeat_interleave(t, dim=0).to(images.device)  # (B*T, 2, 3)
    x = images.flatten(0, 1).movedim(-1, 1).float()  # (B*T, 3, H, W)
    grid = F.affine_grid(theta, list(x.shape), align_corners=False)
    x = F.grid_sample(x, grid, mode="bilinear", align_corners=False)
    return x.round_().clamp_(0, 255).to(torch.uint8).movedim(1, -1).view(b, t, h, w, 3)


def scale_brightness(
    images: torch.Tensor, low: float, high: float, generator: torch.Generator
) -> torch.Tensor:
    """Multiply each sequence by a factor uniform in [low, high], clipped to 0..255."""
    b = images.shape[0]
    factor = (low + (high - low) * _rand((b,), generator)).to(images.device)
    scaled = images.float() * factor.view(b, 1, 1, 1, 1)
    return scaled.round_().clamp_(0, 255).to(torch.uint8)


def occlude_one_view(
    images: dict[str, torch.Tensor], prob: float, generator: torch.Generator
) -> dict[str, torch.Tensor]:
    """With probability ``prob`` per sequence, replace one random view by zeros throughout."""
    cams = list(images)
    b = images[cams[0]].shape[0]
    hit = _rand((b,), generator) < prob
    which = torch.randint(0, len(cams), (b,), generator=generator)
    out = {}
    for i, cam in enumerate(cams):
        blank = (hit & (which == i)).to(images[cam].device)
        out[cam] = images[cam] * (~blank).view(b, 1, 1, 1, 1).to(torch.uint8)
    return out


def augment_batch(batch: Batch, params: AugmentParams, generator: torch.Generator) -> Batch:
    """Crop, brightness and occlusion on the images, noise on the target actions.

    Draws are made on the CPU from ``generator`` in a fixed order, so a run is reproducible
    on any device. Padding steps (mask False) keep zero actions.
    """
    images = dict(batch["images"])
    for cam in images:
        if params.crop_max_px > 0:
            images[cam] = symmetric_crop(images[cam], params.crop_max_px, generator)
        low, high = params.brightness_range
        if (low, high) != (1.0, 1.0):
            images[cam] = scale_brightness(images[cam], low, high, generator)
    if params.occlusion_prob > 0:
        images = occlude_one_view(images, params.occlusion_prob, generator)
    action = batch["action"]
    if params.action_noise_std > 0:
        noise = torch.randn(action.shape, generator=generator).to(action.device)
        action = action + params.action_noise_std * noise * batch["mask"].unsqueeze(-1)
    return {**batch, "images": images, "action": action}
