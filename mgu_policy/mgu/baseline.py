"""The heads' baseline: the task's mean action at each step, or a per-step linear map of the layout."""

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


def task_step_layout_fit(data: EpisodeData, num_tasks: int,
                         alpha: float = 1.0) -> tuple[torch.Tensor, torch.Tensor]:
    """Per (task, step) ridge from the layout targets to the action: an intercept ``(num_tasks, T, A)``
    and a gain ``(num_tasks, T, L, A)`` with ``action ~ intercept + layout @ gain``.

    ``data.layout`` and ``data.action`` are read as they are (the training loop passes standardised
    layouts and normalised actions). Each (task, step) is fitted on the task's episodes real there,
    centred, with ``alpha`` on the gain's squared norm; where fewer than two episodes are real the
    gain is zero and the intercept their mean. Steps past a task's longest episode repeat its last
    real step; a task without episodes is all zero.
    """
    if data.layout is None:
        raise ValueError("action_baseline='task_step_layout' needs layout targets (layout_weight > 0)")
    n, steps, dims = data.action.shape
    width = data.layout.shape[-1]
    intercept = torch.zeros(num_tasks, steps, dims)
    gain = torch.zeros(num_tasks, steps, width, dims)
    eye = alpha * torch.eye(width, dtype=torch.float64)
    for task in range(num_tasks):
        mine = data.task == task
        if not bool(mine.any()):
            continue
        layout, action, mask = data.layout[mine].double(), data.action[mine].double(), data.mask[mine]
        last = -1
        for t in range(steps):
            real = mask[:, t]
            if not bool(real.any()):
                continue
            last = t
            x, y = layout[real, t], action[real, t]
            intercept[task, t] = y.mean(0).float()
            if len(x) < 2:
                continue
            xc, yc = x - x.mean(0), y - y.mean(0)
            w = torch.linalg.solve(xc.T @ xc + eye, xc.T @ yc)
            gain[task, t] = w.float()
            intercept[task, t] = (y.mean(0) - x.mean(0) @ w).float()
        intercept[task, last + 1:] = intercept[task, last]
        gain[task, last + 1:] = gain[task, last]
    return intercept, gain


def lookup(table: torch.Tensor, task: torch.Tensor, time: torch.Tensor) -> torch.Tensor:
    """``table[task, min(time, T - 1)]``: ``task`` ``(B,)`` with ``time`` ``(B, S)`` -> ``(B, S, ...)``,
    or ``time`` ``(B,)`` -> ``(B, ...)`` (the table's trailing dimensions kept)."""
    time = time.clamp(0, table.shape[1] - 1)
    if time.dim() == 1:
        return table[task, time]
    return table[task.unsqueeze(1).expand_as(time), time]
