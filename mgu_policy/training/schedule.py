"""The learning rate per optimiser step: linear warm-up, then constant or cosine decay."""

from __future__ import annotations

import math
from typing import Any

import torch

MAX_WARMUP_SHARE = 4  # the warm-up takes at most 1/4 of a run's steps


def lr_at(step: int, total_steps: int, config: Any) -> float:
    """The learning rate of optimiser step ``step`` (0-based) of a run of ``total_steps``.

    With W = ``config.warmup_steps`` (at most a quarter of the run, so that a short run, a
    smoke test, still reaches lr and decays), lr = ``config.lr`` and f = ``config.lr_final_fraction``:

    - warm-up, step < W: lr * (step + 1) / W (reaches lr at step W - 1);
    - ``lr_schedule == "constant"``: lr afterwards;
    - ``lr_schedule == "cosine"``: lr_end + (lr - lr_end) * (1 + cos(pi * p)) / 2 with
      lr_end = f * lr and p = (step - W) / (total_steps - 1 - W), clipped to [0, 1]: lr at
      step W, lr_end at the last step, total_steps - 1.
    """
    lr = config.lr
    warmup = min(config.warmup_steps, total_steps // MAX_WARMUP_SHARE)
    if step < warmup:
        return lr * (step + 1) / warmup
    if config.lr_schedule == "constant":
        return lr
    lr_end = lr * config.lr_final_fraction
    progress = min(1.0, max(0.0, (step - warmup) / max(1, total_steps - 1 - warmup)))
    return lr_end + (lr - lr_end) * 0.5 * (1.0 + math.cos(math.pi * progress))


def make_scheduler(optimizer: torch.optim.Optimizer, total_steps: int,
                   config: Any) -> torch.optim.lr_scheduler.LambdaLR:
    """A scheduler that sets the optimiser's lr to :func:`lr_at` before every step.

    Step it after every ``optimizer.step()``; its ``state_dict`` (the step count) belongs in
    the training state, so that a resumed run continues the same schedule.
    """
    return torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda step: lr_at(step, total_steps, config) / config.lr)
