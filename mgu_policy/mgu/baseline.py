"""The task's mean action at each step, the baseline the heads' residual is added to."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

if TYPE_CHECKING:  # the model reads the table; only the training loop makes one
    from mgu_policy.training.data import EpisodeData


def task_step_means(data: EpisodeData, num_tasks: int) -> torch.Tensor:
    """Mean action ``(num_tasks, T, A)`` at each (task, step) over the task's episodes real there.

    ``data.action`` is read as it is (the training loop passes normalised actions). Steps past
    a task's longest episode repeat its last real step; a task without episodes is all zero.
    """
    n, steps, dims = data.action.shape
    table = torch.zeros(num_tasks, steps, dims)
    for task in range(num_tasks):
        if not bool((data.task == task).any()):
            continue
        mean, count = data.task_step_mean(task)
        last = int((count[:, 0] > 0).nonzero().max())
        mean[last + 1:] = mean[last]
        table[task] = mean
    return table


def lookup(table: torch.Tensor, task: torch.Tensor, time: torch.Tensor) -> torch.Tensor:
    """``table[task, min(time, T - 1)]``: ``task`` ``(B,)`` with ``time`` ``(B, S)`` -> ``(B, S, A)``,
    or ``time`` ``(B,)`` -> ``(B, A)``."""
    time = time.clamp(0, table.shape[1] - 1)
    if time.dim() == 1:
        return table[task, time]
    return table[task.unsqueeze(1).expand_as(time), time]
