"""The policy API shared by every model in this package (MGU family and ACT)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import torch
from torch import nn

Batch = dict[str, Any]
"""A training batch (all tensors on the model's device):

- ``images``: ``{camera: uint8 tensor (B, T, H, W, 3)}`` in the config's camera order;
- ``task``: ``int64 (B,)`` task index (one-hot order of the dataset's ``task_names``);
- ``action``: ``float32 (B, T, A)`` normalised actions;
- ``mask``: ``bool (B, T)``, True where the step is real (False past an episode's end).
"""


class Policy(nn.Module, ABC):
    """A visuomotor policy: three images and a task one-hot in, a joint command out.

    Subclasses hold their config in ``self.config`` and their normaliser (action mean/std)
    as buffers, so a checkpoint of the module's ``state_dict`` plus ``config.json`` is the
    whole model.
    """

    @abstractmethod
    def reset(self) -> None:
        """Forget the episode so far (recurrent state, action-chunk buffers)."""

    @abstractmethod
    def act(self, images: dict[str, np.ndarray], task: int) -> np.ndarray:
        """One control step.

        Args:
            images: ``{camera: uint8 (H, W, 3)}`` for the cameras in the config; a camera
                missing from the dict (or given as ``None``) is treated as blanked.
            task: task index in the one-hot order.

        Returns:
            float32 ``(A,)`` absolute joint targets in physical units (de-normalised).
        """

    @abstractmethod
    def forward(self, batch: Batch) -> tuple[torch.Tensor, dict[str, float]]:
        """Training loss on a batch of sequences and a dict of named scalar terms."""

    def telemetry(self) -> dict[str, np.ndarray]:
        """What the last ``act`` step exposed for logging (gate weights, latents); may be empty."""
        return {}
