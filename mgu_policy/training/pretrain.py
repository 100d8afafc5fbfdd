"""Perception pre-training: the view encoders first learn to read the layout from many rendered frames."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from mgu_policy.mgu.encoders import images_to_float
from mgu_policy.training.augment import AugmentParams, augment_batch
from mgu_policy.training.state import preserved_rng

PretrainFn = Callable[[int], tuple[dict[str, np.ndarray], np.ndarray]]
"""``n`` -> ``n`` frames ``{camera: uint8 (n, H, W, 3)}`` and their layout targets ``(n, L)``."""


class LayoutHeads(nn.Module):
    """One linear read-out per view from the ReLU of its first FC layer's image part to the layout."""

    def __init__(self, encoders: nn.ModuleDict, layout_dim: int) -> None:
        super().__init__()
        self.heads = nn.ModuleDict({cam: nn.Linear(enc.fc1_features.out_features, layout_dim)
                                    for cam, enc in encoders.items()})

    def forward(self, encoders: nn.ModuleDict, frames: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """``{camera: (N, L)}`` predictions from uint8 ``(N, H, W, 3)`` frames."""
        return {cam: self.heads[cam](F.relu(enc.features(images_to_float(frames[cam]))))
                for cam, enc in encoders.items()}


class Pretrained(NamedTuple):
    """What :func:`pretrain_encoders` returns besides the trained encoders."""

    metrics: dict[str, float]  # pretrain_loss_<camera>: the last 10 % of steps' mean loss (1 = knowing nothing)
    heads: LayoutHeads  # the read-outs it trained (not part of any policy)
    mean: torch.Tensor  # (L,) the targets' standardisation
    std: torch.Tensor


def pretrain_encoders(encoders: nn.ModuleDict, images: dict[str, np.ndarray], targets: np.ndarray, *,
                      steps: int, batch_size: int = 64, lr: float = 2e-3, seed: int = 0,
                      augment: AugmentParams | None = None,
                      on_step: Callable[[int], None] | None = None) -> Pretrained:
    """Train ``encoders`` (in place) with temporary :class:`LayoutHeads` to regress ``targets``.

    Each step draws ``batch_size`` frames (the same for every view), augments them as one-frame
    sequences with ``augment`` (its occlusion is switched off: a blanked view shows no layout)
    and minimises the sum over views of the MSE on the standardised targets (AdamW, ``lr``).
    Every draw comes from generators seeded by ``seed``.

    Returns:
        :class:`Pretrained`: the losses, the heads and the targets' standardisation.

    Raises:
        ValueError: no frames, a camera missing, a frame count that differs from the targets',
            or targets that are not finite.
    """
    targets_t = torch.as_tensor(np.asarray(targets), dtype=torch.float32)
    n = targets_t.shape[0]
    if n < 2 or targets_t.dim() != 2 or not bool(torch.isfinite(targets_t).all()):
        raise ValueError(f"pre-training needs finite (N >= 2, L) layout targets, got {tuple(targets_t.shape)}")
    for cam in encoders:
        if cam not in images or len(images[cam]) != n:
            raise ValueError(f"pre-training frames must hold {n} images of camera {cam!r}")
    mean, std = targets_t.mean(dim=0), targets_t.std(dim=0, correction=0).clamp_min(1e-6)
    y_all = (targets_t - mean) / std
    frames = {cam: torch.as_tensor(np.asarray(images[cam])) for cam in encoders}
    torch.manual_seed(seed)  # the heads' initialisation
    heads = LayoutHeads(encoders, targets_t.shape[1])
    params = list(encoders.parameters()) + list(heads.parameters())
    optimizer = torch.optim.AdamW(params, lr=lr)
    draws, aug_gen = torch.Generator().manual_seed(seed), torch.Generator().manual_seed(seed + 1)
    aug = augment or AugmentParams()
    aug = AugmentParams(aug.crop_max_px, aug.brightness_range, 0.0, 0.0, aug.shift_max_px)
    tail = max(1, steps // 10)
    sums = {cam: 0.0 for cam in encoders}
    for step in range(steps):
        idx = torch.randint(0, n, (batch_size,), generator=draws)
        batch = {"images": {cam: x[idx].unsqueeze(1) for cam, x in frames.items()},
                 "mask": torch.ones(batch_size, 1, dtype=torch.bool), "action": torch.zeros(batch_size, 1, 1)}
        shown = {cam: x[:, 0] for cam, x in augment_batch(batch, aug, aug_gen)["images"].items()}
        y = y_all[idx]
        losses = {cam: F.mse_loss(pred, y) for cam, pred in heads(encoders, shown).items()}
        optimizer.zero_grad(set_to_none=True)
        sum(losses.values()).backward()
        optimizer.step()
        if step >= steps - tail:
            for cam, loss in losses.items():
                sums[cam] += float(loss.detach()) / tail
        if on_step is not None:
            on_step(step)
    return Pretrained({f"pretrain_loss_{cam}": round(v, 5) for cam, v in sums.items()}, heads, mean, std)


@torch.no_grad()
def localisation_rmse(encoders: nn.ModuleDict, fit: Pretrained, images: dict[str, np.ndarray],
                      targets: np.ndarray) -> dict[str, np.ndarray]:
    """Per view, the RMSE ``(L,)`` of the pre-trained heads' predictions of ``targets`` (their units)."""
    frames = {cam: torch.as_tensor(np.asarray(images[cam])) for cam in encoders}
    preds = fit.heads(encoders, frames)
    y = torch.as_tensor(np.asarray(targets), dtype=torch.float32)
    return {cam: ((p * fit.std + fit.mean - y).square().mean(dim=0).sqrt()).numpy() for cam, p in preds.items()}


def pretrain_run(policy, config: Any, pretrain_fn: PretrainFn | None, seed: int, out: Path,
                 device: torch.device) -> float:
    """Perception pre-training of a new run's encoders; returns its seconds (rendering included)."""
    if pretrain_fn is None:
        raise ValueError("pretrain_steps > 0 needs rendered layouts: pass pretrain_fn (`mgu train` passes "
                         "the kitchen's renderer)")
    if device.type != "cpu":
        raise ValueError("perception pre-training runs on the CPU only for now; train with --device cpu")
    started = time.perf_counter()
    images, targets = pretrain_fn(config.pretrain_layouts)
    with preserved_rng():
        fit = pretrain_encoders(policy.encoders, images, targets, steps=config.pretrain_steps,
                                batch_size=config.pretrain_batch, lr=config.lr, seed=seed + 2,
                                augment=AugmentParams.from_config(config))
    seconds = time.perf_counter() - started
    record = {**fit.metrics, "layouts": config.pretrain_layouts, "steps": config.pretrain_steps,
              "seconds": round(seconds, 1)}
    (out / "pretrain.json").write_text(json.dumps(record, indent=1))
    return seconds
