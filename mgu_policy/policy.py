"""The policy API shared by every model in this package (MGU family and ACT)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, NamedTuple

import numpy as np
import torch
from torch import nn

Batch = dict[str, Any]
"""A training batch (all tensors on the model's device):

- ``images``: ``{camera: uint8 tensor (B, T, H, W, 3)}`` in the config's camera order;
- ``task``: ``int64 (B,)`` task index (one-hot order of the dataset's ``task_names``);
- ``action``: ``float32 (B, T, A)`` normalised actions;
- ``mask``: ``bool (B, T)``, True where the step is real (False past an episode's end);
- optional ``time``: ``int64 (B, T)``, each step's index in its episode (when the sequences
  are windows, :func:`mgu_policy.training.data.crop_windows`; else 0, 1, ...).
"""


class Objective(NamedTuple):
    """A forward pass on a batch as the training loop sees it.

    - ``loss``: the scalar to minimise.
    - ``metrics``: its named terms as floats (what ``forward`` returns).
    - ``parts``: the weighted terms whose sum is ``loss``, still in the graph, e.g.
      ``{"action": lambda1 * mse, "kl": lambda3 * kl}``, so that the gradient each puts on
      the parameters can be measured; may be empty.
    - ``samples``: detached per-entry values over the real steps of the batch, pooled over
      an epoch by the loop, e.g. ``action_sq_err`` ``(N, A)`` (normalised units); may be
      empty.
    """

    loss: torch.Tensor
    metrics: dict[str, float]
    parts: dict[str, torch.Tensor]
    samples: dict[str, torch.Tensor]


class Policy(nn.Module, ABC):
    """A visuomotor policy: three images and a task one-hot in, a joint command out.

    Subclasses hold their config in ``self.config`` and their normaliser (action mean/std)
    as buffers, so a checkpoint of the module's ``state_dict`` plus ``config.json`` is the
    whole model. The buffers are named ``action_mean`` and ``action_std`` (float32 ``(A,)``),
    so that the training loop can fill them with :meth:`set_action_stats`.
    """

    def training_view(self, batch: Batch, generator: torch.Generator) -> tuple[Batch, torch.Generator]:
        """What one training step learns from, for the loop to augment, and the generator of
        its augmentation: by default the batch itself and the loop's ``generator``.

        A model that learns from samples of the sequences (ACT: a few frames of each and their
        action chunks) returns those samples as one-frame sequences instead, so that the loop
        (:func:`mgu_policy.training.augment.augment_batch`, the one place augmentation happens)
        crops the frames the step uses, not the whole sequences.
        """
        return batch, generator

    def set_action_stats(self, mean: np.ndarray | torch.Tensor, std: np.ndarray | torch.Tensor):
        """Store the training split's per-dimension action mean and std in the buffers.

        Raises:
            ValueError: a shape differs from the ``action_mean``/``action_std`` buffers, or a
                std is not positive.
        """
        for name, value in (("action_mean", mean), ("action_std", std)):
            buffer = getattr(self, name)
            value = torch.as_tensor(value, dtype=buffer.dtype)
            if value.shape != buffer.shape:
                raise ValueError(f"{name} must have shape {tuple(buffer.shape)}, "
                                 f"got {tuple(value.shape)}")
            if name == "action_std" and not bool((value > 0).all()):
                raise ValueError(f"action_std must be positive, got {value.tolist()}")
            buffer.copy_(value)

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

    def objective(self, batch: Batch) -> Objective:
        """:meth:`forward` with what the training loop logs besides: by default nothing."""
        loss, metrics = self(batch)
        return Objective(loss, metrics, {}, {})

    def fit_buffers(self, state: dict[str, torch.Tensor]) -> None:
        """Before a checkpoint's ``state`` is loaded: give the buffers whose size the training data
        decided (e.g. the MGU's baseline table) the checkpoint's shapes; by default nothing."""

    def encoder_parameters(self) -> list[nn.Parameter]:
        """The parameters whose gradient per loss term the training loop logs; may be empty."""
        return []

    def telemetry(self) -> dict[str, np.ndarray]:
        """What the last ``act`` step exposed for logging (gate weights, latents); may be empty."""
        return {}
