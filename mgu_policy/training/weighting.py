"""Weights for the action loss, per (task, step, joint) or per step (`MGUConfig.step_weighting`)."""

from __future__ import annotations

import torch

from mgu_policy.training.data import EpisodeData


def step_weights(data: EpisodeData, num_tasks: int, floor: float) -> torch.Tensor:
    """Action-loss weights ``(num_tasks, T, A)``: 1 / max(variance across the task's episodes, floor).

    The variance is of ``data.action`` (normalised units) at each (task, step, joint) over the
    task's episodes real at that step; entries no episode reaches get weight 0. The table is
    scaled so that its mean over the real (episode, step, joint) entries of ``data`` is 1.
    """
    n, steps, dims = data.action.shape
    table = torch.zeros(num_tasks, steps, dims)
    for task in range(num_tasks):
        mine = data.task == task
        if not bool(mine.any()):
            continue
        actions, mask = data.action[mine], data.mask[mine].unsqueeze(-1).float()  # (n_t, T, A), (n_t, T, 1)
        mean, count = data.task_step_mean(task)
        var = ((actions - mean).square() * mask).sum(dim=0) / count.clamp_min(1)
        table[task] = torch.where(count > 0, 1.0 / var.clamp_min(floor), torch.zeros_like(var))
    per_entry = table[data.task] * data.mask.unsqueeze(-1)
    return table / (per_entry.sum() / (data.mask.sum() * dims)).clamp_min(1e-12)


def keyframe_weights(data: EpisodeData, floor: float) -> torch.Tensor:
    """Per-step weights ``(N, T, A)``: how far each step's action is from continuing the motion.

    e_t = ||a_t - (2 a_{t-1} - a_{t-2})||^2 over the joints (``data.action``, normalised units),
    for t >= 2 of each episode's real steps; steps 0 and 1 take e_2. Each weight is
    max(e_t, ``floor`` x the mean of e), the same for every joint of the step, scaled so that the
    mean over the real entries is 1.
    """
    action, mask = data.action, data.mask
    n, steps, dims = action.shape
    err = torch.zeros(n, steps)
    if steps >= 3:
        err[:, 2:] = (action[:, 2:] - 2 * action[:, 1:-1] + action[:, :-2]).square().sum(dim=-1)
        err[:, :2] = err[:, 2:3]
    real = mask & torch.cat([mask[:, :1].expand(n, min(2, steps)), mask[:, :max(steps - 2, 0)]], dim=1)
    err = err * real  # an extrapolation across the episode's end means nothing
    mean = err[mask].mean().clamp_min(1e-12) if bool(mask.any()) else torch.tensor(1.0)
    weight = torch.maximum(err, floor * mean) * mask
    weight = weight / (weight.sum() / mask.sum().clamp_min(1)).clamp_min(1e-12)
    return weight.unsqueeze(-1).expand(n, steps, dims).clone()
