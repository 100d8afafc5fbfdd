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
    the resize is bilinear (``align_corners=False``).

    Args:
        images: float ``(B, T, H, W, 3)``.
        max_px: largest trim per side.
        generator: source of the draws.

    Returns:
        float ``(B, T, H, W, 3)``, a new tensor.
    """
    b, t, h, w, _ = images.shape
    trims = torch.randint(0, max_px + 1, (b, 2), generator=generator).tolist()  # [k_v, k_h]
    out = images.clone()
    for i, (kv, kh) in enumerate(trims):
        if kv or kh:
            crop = images[i, :, kv:h - kv, kh:w - kh].contiguous().permute(0, 3, 1, 2)
            resized = F.interpolate(crop, size=(h, w), mode="bilinear", align_corners=False)
            out[i] = resized.permute(0, 2, 3, 1)  # (T, H, W, 3)
    return out


def brightness_factors(
    batch_size: int, low: float, high: float, generator: torch.Generator
) -> torch.Tensor:
    """One brightness factor per sequence, uniform in [low, high]: float ``(B,)``."""
    return low + (high - low) * _rand((batch_size,), generator)


def occluded_views(
    batch_size: int, num_views: int, prob: float, generator: torch.Generator
) -> torch.Tensor:
    """Which view to blank in which sequence: bool ``(B, V)``, at most one True per row.

    Each sequence is hit with probability ``prob``; a hit blanks one view drawn uniformly.
    """
    hit = _rand((batch_size,), generator) < prob
    which = torch.randint(0, num_views, (batch_size,), generator=generator)
    return F.one_hot(which, num_views).bool() & hit.unsqueeze(1)


def augment_batch(batch: Batch, params: AugmentParams, generator: torch.Generator) -> Batch:
    """Crop, brightness and one-view occlusion on the images, noise on the target actions.

    Every draw is made on the CPU from ``generator`` in a fixed order, so a run is
    reproducible on any device. The images stay uint8 (each view is rounded once, after crop
    and brightness); padding steps (mask False) keep zero actions.
    """
    images = dict(batch["images"])
    b = batch["mask"].shape[0]
    low, high = params.brightness_range
    blank = occluded_views(b, len(images), params.occlusion_prob, generator)
    for i, cam in enumerate(images):
        keep = (~blank[:, i]).float()
        if params.crop_max_px > 0 or (low, high) != (1.0, 1.0):
            x = images[cam].float()
            if params.crop_max_px > 0:
                x = symmetric_crop(x, params.crop_max_px, generator)
            scale = brightness_factors(b, low, high, generator) * keep
            x.mul_(scale.to(x.device).view(b, 1, 1, 1, 1))
            images[cam] = x.round_().clamp_(0, 255).to(torch.uint8)
        elif bool(blank[:, i].any()):
            images[cam] = images[cam] * keep.to(torch.uint8).to(images[cam].device).view(
                b, 1, 1, 1, 1)
    action = batch["action"]
    if params.action_noise_std > 0:
        noise = torch.randn(action.shape, generator=generator).to(action.device)
        action = action + params.action_noise_std * noise * batch["mask"].unsqueeze(-1)
    return {**batch, "images": images, "action": action}
