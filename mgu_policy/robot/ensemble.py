"""Temporal ensembling: a weighted average of every past chunk's prediction for this step.

numpy only, so that the torch policy (:class:`mgu_policy.act.model.ACTPolicy`) and the
torch-free runtime (:class:`mgu_policy.robot.runtime.PolicyRuntime`) run the same code.
"""

from __future__ import annotations

import math

import numpy as np


class TemporalEnsembler:
    """Keeps the chunks predicted at the last k steps and averages what they say about now.

    At step t the chunk predicted at step s (t - k < s <= t) contributes its entry t - s.
    Predictions are ordered oldest first and weighted w_i = exp(-m * i), so with m > 0 the
    oldest prediction weighs most (ACT's choice, Zhao et al. 2023, §III-C).

    After each :meth:`update`, ``last_preds`` holds the ``(n, A)`` predictions averaged,
    ``last_count`` is n and ``last_spread`` their standard deviation over the n predictions
    (unbiased), averaged over the A actions (0.0 for a single prediction).
    """

    def __init__(self, chunk_size: int, decay: float) -> None:
        self.chunk_size = chunk_size
        self.decay = decay
        self.reset()

    def reset(self) -> None:
        self.step = 0
        self._chunks: list[tuple[int, np.ndarray]] = []
        self.last_count = 0
        self.last_spread = 0.0
        self.last_preds = np.zeros((0, 0), np.float32)

    def update(self, chunk: np.ndarray) -> np.ndarray:
        """Add the chunk predicted now and return the ensembled action for this step.

        Args:
            chunk: ``(k, A)`` predicted at the current step (float32 or float64).

        Returns:
            ``(A,)`` weighted average over every chunk that covers the current step, in the
            chunk's dtype.
        """
        self._chunks.append((self.step, np.asarray(chunk)))
        self._chunks = [(s, c) for s, c in self._chunks if self.step - s < self.chunk_size]
        preds = np.stack([c[self.step - s] for s, c in self._chunks])  # (n, A), oldest first
        weights = np.array([math.exp(-self.decay * i) for i in range(len(preds))], preds.dtype)
        action = (weights[:, None] * preds).sum(0) / weights.sum()
        self.last_count = len(preds)
        self.last_preds = preds
        self.last_spread = float(preds.std(0, ddof=1).mean()) if len(preds) > 1 else 0.0
        self.step += 1
        return action
