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
    target_noise_std: float = 0.0
    shift_max_px: int = 0

    @classmethod
    def from_config(cls, config: Any) -> AugmentParams:
        """Read the same-named fields of a model config; a field it lacks stays off."""
        return cls(**{name: getattr(config, name) for name in cls.__dataclass_fields__
                      if hasattr(config, name)})


FIXED_POINT_BITS = 6  # brightness in steps of 1/64: 255 * 2 * 64 + 32 fits in int16


def _rand(shape: tuple[int, ...], generator: torch.Generator) -> torch.Tensor:
    return torch.rand(shape, generator=generator)


def symmetric_crop(
    images: torch.Tensor, max_px: int, generator: torch.Generator
) -> torch.Tensor:
    """Trim k_v rows from top and bottom and k_h columns from left and right, resize back.

    k_v, k_h are drawn uniformly in 0..max_px per sequence (the same for all its frames);
    the resize is bilinear (``align_corners=False``), computed on uint8 directly.

    Args:
        images: uint8 ``(B, T, H, W, 3)``.
        max_px: largest trim per side.
        generator: source of the draws.

    Returns:
        uint8 ``(B, T, H, W, 3)``, a new tensor.
    """
    b, t, h, w, _ = images.shape
    trims = torch.randint(0, max_px + 1, (b, 2), generator=generator).tolist()  # [k_v, k_h]
    out = images.clone()
    groups: dict[tuple[int, int], list[int]] = {}
    for i, (kv, kh) in enumerate(trims):
        if kv or kh:
            groups.setdefault((kv, kh), []).append(i)
    for (kv, kh), rows in groups.items():  # one resize per distinct trim, not per sequence
        crop = images[rows, :, kv:h - kv, kh:w - kh].flatten(0, 1).permute(0, 3, 1, 2)
        resized = F.interpolate(crop, size=(h, w), mode="bilinear", align_corners=False)
        out[rows] = resized.permute(0, 2, 3, 1).unflatten(0, (len(rows), t))  # (n, T, H, W, 3)
    return out


def random_shift(images: torch.Tensor, max_px: int, generator: torch.Generator) -> torch.Tensor:
    """Pad every side by ``max_px`` (edge pixels repeated) and crop back at a random offset.

    The offset (dy, dx), each uniform in -max_px..max_px, is drawn per sequence and is the
    same for all its frames: the scene translates by whole pixels, its scale unchanged.

    Args:
        images: uint8 ``(B, T, H, W, 3)``.

    Returns:
        uint8 ``(B, T, H, W, 3)``, a new tensor.
    """
    b, t, h, w, c = images.shape
    offsets = torch.randint(0, 2 * max_px + 1, (b, 2), generator=generator).tolist()
    flat = images.permute(0, 1, 4, 2, 3).reshape(b, t * c, h, w).float()
    padded = F.pad(flat, (max_px, max_px, max_px, max_px), mode="replicate")
    out = torch.stack([padded[i, :, dy:dy + h, dx:dx + w] for i, (dy, dx) in enumerate(offsets)])
    return out.to(torch.uint8).reshape(b, t, c, h, w).permute(0, 1, 3, 4, 2).contiguous()


def brightness_factors(
    batch_size: int, low: float, high: float, generator: torch.Generator
) -> torch.Tensor:
    """One brightness factor per sequence, uniform in [low, high]: float ``(B,)``."""
    return low + (high - low) * _rand((batch_size,), generator)


def scale_brightness(images: torch.Tensor, factors: torch.Tensor) -> torch.Tensor:
    """Multiply each sequence of uint8 ``(B, T, H, W, 3)`` images by its factor, clip to 255.

    Integer arithmetic with the factor rounded to a multiple of 1/64 (five times faster than
    float on CPU); a factor of 0 blanks the sequence.
    """
    if float(factors.max()) > 2.0 or float(factors.min()) < 0.0:
        raise ValueError(f"brightness factors must be in [0, 2], got {factors.tolist()}")
    b = images.shape[0]
    fixed = (factors * (1 << FIXED_POINT_BITS)).round().to(torch.int16).to(images.device)
    x = images.to(torch.int16).mul_(fixed.view(b, 1, 1, 1, 1))
    x = x.add_(1 << (FIXED_POINT_BITS - 1)).bitwise_right_shift_(FIXED_POINT_BITS)
    return x.clamp_(max=255).to(torch.uint8)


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
    """Crop, shift, brightness and one-view occlusion on the images, noise on the target actions.

    Every draw is made on the CPU from ``generator`` in a fixed order, so a run is
    reproducible on any device. Images stay uint8 throughout; the occlusion is applied as a
    brightness factor of 0. Padding steps (mask False) keep zero actions.
    """
    images = dict(batch["images"])
    b = batch["mask"].shape[0]
    low, high = params.brightness_range
    blank = occluded_views(b, len(images), params.occlusion_prob, generator)
    for i, cam in enumerate(images):
        if params.crop_max_px > 0:
            images[cam] = symmetric_crop(images[cam], params.crop_max_px, generator)
        if params.shift_max_px > 0:
            images[cam] = random_shift(images[cam], params.shift_max_px, generator)
        factors = torch.ones(b)
        if (low, high) != (1.0, 1.0):
            factors = brightness_factors(b, low, high, generator)
        factors = factors * (~blank[:, i])
        if bool((factors != 1.0).any()):
            images[cam] = scale_brightness(images[cam], factors)
    action = batch["action"]
    if params.target_noise_std > 0:
        noise = torch.randn(action.shape, generator=generator).to(action.device)
        action = action + params.target_noise_std * noise * batch["mask"].unsqueeze(-1)
    return {**batch, "images": images, "action": action}
