"""Training samples from whole sequences: which time steps to use, and their action chunks."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from mgu_policy.policy import Batch


@dataclass
class ChunkSamples:
    """One observation and its target chunk per sample (N samples in all)."""

    images: dict[str, torch.Tensor]
    """``{camera: uint8 (N, H, W, 3)}``, the frames at the chosen steps."""
    task: torch.Tensor
    """int64 ``(N,)``."""
    action: torch.Tensor
    """``(N, k, A)`` normalised targets a[t:t+k], zero where not valid."""
    valid: torch.Tensor
    """bool ``(N, k)``, False for steps past the episode's end."""


def random_steps(mask: torch.Tensor, per_sequence: int,
                 generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Up to ``per_sequence`` distinct real steps of each sequence, uniformly at random.

    A sequence with fewer real steps gives all of them.

    Args:
        mask: bool ``(B, T)``.
        per_sequence: steps drawn per sequence.
        generator: random source (the global one by default).

    Returns:
        ``(sequence, step)`` indices, each int64 ``(N,)``, sequence-major.
    """
    b, t = mask.shape
    scores = torch.rand(b, t, generator=generator).to(mask.device)
    scores = scores.masked_fill(~mask, -1.0)
    steps = scores.topk(min(per_sequence, t), dim=1).indices  # (B, S)
    keep = mask.gather(1, steps)  # (B, S)
    seq = torch.arange(b, device=mask.device)[:, None].expand_as(steps)
    return seq[keep], steps[keep]


def strided_steps(mask: torch.Tensor, stride: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The real steps 0, stride, 2*stride, ... of every sequence (deterministic)."""
    grid = torch.zeros_like(mask)
    grid[:, ::stride] = True
    seq, step = (mask & grid).nonzero(as_tuple=True)
    return seq, step


def gather_chunks(batch: Batch, seq: torch.Tensor, start: torch.Tensor,
                  chunk_size: int) -> ChunkSamples:
    """Frames at ``(seq, start)`` and target chunks a[start:start+k] with their validity.

    Entries at or past the episode's end (``mask`` False, or start+j >= T) are marked
    invalid and zeroed, so nothing there can reach a loss.

    Args:
        batch: sequences, see :data:`mgu_policy.policy.Batch`.
        seq: int64 ``(N,)`` sequence indices.
        start: int64 ``(N,)`` time steps, each real.
        chunk_size: k.
    """
    mask = batch["mask"]
    t = mask.shape[1]
    offsets = start[:, None] + torch.arange(chunk_size, device=mask.device)  # (N, k)
    inside = offsets < t
    offsets = offsets.clamp(max=t - 1)
    valid = inside & mask[seq[:, None], offsets]  # (N, k)
    action = batch["action"][seq[:, None], offsets]  # (N, k, A)
    action = torch.where(valid[..., None], action, torch.zeros_like(action))
    images = {cam: frames[seq, start] for cam, frames in batch["images"].items()}
    return ChunkSamples(images=images, task=batch["task"][seq], action=action, valid=valid)


def masked_l1(pred: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean absolute error over the valid (sample, step, joint) entries only.

    Args:
        pred: ``(N, k, A)``.
        target: ``(N, k, A)``.
        valid: bool ``(N, k)``.
    """
    err = torch.where(valid[..., None], (pred - target).abs(), torch.zeros_like(pred))
    count = valid.sum() * pred.shape[-1]
    return err.sum() / count.clamp(min=1)
