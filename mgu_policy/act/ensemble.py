"""Temporal ensembling: a weighted average of every past chunk's prediction for this step."""

from __future__ import annotations

import math

import torch


class TemporalEnsembler:
    """Keeps the chunks predicted at the last k steps and averages what they say about now.

    At step t the chunk predicted at step s (t - k < s <= t) contributes its entry t - s.
    Predictions are ordered oldest first and weighted w_i = exp(-m * i), so with m > 0 the
    oldest prediction weighs most (ACT's choice, Zhao et al. 2023, §III-C).
    """

    def __init__(self, chunk_size: int, decay: float) -> None:
        self.chunk_size = chunk_size
        self.decay = decay
        self.reset()

    def reset(self) -> None:
        self.step = 0
        self._chunks: list[tuple[int, torch.Tensor]] = []
        self.last_count = 0
        self.last_spread = 0.0

    def update(self, chunk: torch.Tensor) -> torch.Tensor:
        """Add the chunk predicted now and return the ensembled action for this step.

        Args:
            chunk: ``(k, A)`` predicted at the current step.

        Returns:
            ``(A,)`` weighted average over every chunk that covers the current step.
        """
        self._chunks.append((self.step, chunk))
        self._chunks = [(s, c) for s, c in self._chunks if self.step - s < self.chunk_size]
        preds = torch.stack([c[self.step - s] for s, c in self._chunks])  # (n, A), oldest first
        weights = torch.tensor([math.exp(-self.decay * i) for i in range(len(preds))],
                               dtype=preds.dtype, device=preds.device)
        action = (weights[:, None] * preds).sum(0) / weights.sum()
        self.last_count = len(preds)
        self.last_spread = float(preds.std(0).mean()) if len(preds) > 1 else 0.0
        self.step += 1
        return action
