"""The MGU's privileged layout terms: the read-outs of the layout, their predictions and the steps they count."""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from mgu_policy.mgu.config import MGUConfig
from mgu_policy.mgu.losses import masked_mean
from mgu_policy.policy import Batch

Step = Any  # mgu_policy.mgu.model.Step (stacked per step); that module imports this one


def layout_readout(c: MGUConfig, num_views: int) -> nn.Module | None:
    """The linear read-out of the layout from ``c.layout_stage`` (None when the loss is off)."""
    if c.layout_weight <= 0:
        return None
    if c.layout_stage == "hidden":
        return nn.Linear(c.gru_hidden, c.layout_dim)
    if c.layout_stage in ("fused", "views_shared"):
        return nn.Linear(c.latent_dim, c.layout_dim)
    return nn.ModuleList([nn.Linear(c.latent_dim, c.layout_dim) for _ in range(num_views)])


def layout_prediction(readout: nn.Module, stage: str, seq: Step) -> torch.Tensor:
    """The read-out's layout prediction ``(B, T, L)``, or ``(B, T, V, L)`` for ``views`` and
    ``views_shared`` (one read-out per view, or one for all of them)."""
    if stage == "hidden":
        return readout(seq.hidden)
    if stage == "fused":
        return readout(seq.fused_mean)
    if stage == "views_shared":
        return readout(seq.view_means)
    return torch.stack([head(seq.view_means[:, :, i]) for i, head in enumerate(readout)], dim=2)


def layout_mask(batch: Batch, steps: int) -> torch.Tensor:
    """The steps the layout terms count: the real ones, and with ``steps`` > 0 (``layout_steps``)
    only those before that step of the episode (``batch["time"]`` for windows, else the position)."""
    mask = batch["mask"]
    if steps <= 0:
        return mask
    time = batch.get("time")
    if time is None:
        time = torch.arange(mask.shape[1], device=mask.device).expand(mask.shape)
    return mask & (time < steps)


def column_weights(c: MGUConfig, task: torch.Tensor) -> torch.Tensor | None:
    """Each episode's weights ``(B, L)`` over the layout targets' columns: 1 on the columns
    ``c.layout_columns`` lists for its task (all of them for a task it does not name), 0 elsewhere;
    None when ``layout_columns`` is empty (every column counts for every task)."""
    if not c.layout_columns:
        return None
    table = torch.ones(c.num_tasks, c.layout_dim, device=task.device)
    for name, columns in c.layout_columns.items():
        row = c.task_names.index(name)
        table[row] = 0.0
        table[row, list(columns)] = 1.0
    return table[task]


def layout_terms(c: MGUConfig, readout: nn.Module | None, baseline_readout: nn.Module | None,
                 seq: Step, batch: Batch) -> dict[str, torch.Tensor]:
    """The unweighted layout terms of a batch: ``layout`` (``readout`` at ``c.layout_stage``) and
    ``layout_baseline`` (``baseline_readout`` on h_t, with ``action_baseline='task_step_layout'``),
    each the MSE to the standardised targets over :func:`layout_mask`'s steps (``layout`` over
    :func:`column_weights`' columns, the baseline's over all of them: its map reads every one);
    none without ``readout``.

    Raises:
        ValueError: the batch has no layout targets.
    """
    if readout is None:
        return {}
    if "layout" not in batch:
        raise ValueError("layout_weight > 0 needs layout targets in the batch (train with "
                         "`mgu train`, which computes them from the episodes' simulator state)")
    mask = layout_mask(batch, c.layout_steps)
    pred = layout_prediction(readout, c.layout_stage, seq)
    target = batch["layout"] if pred.dim() == 3 else batch["layout"].unsqueeze(2)
    error = (pred - target).square()  # (B, T, L) or (B, T, V, L)
    weights = column_weights(c, batch["task"])
    if weights is None:
        per_step = error.flatten(2).mean(dim=-1)
    else:
        weights = weights.view(weights.shape[0], *([1] * (error.dim() - 2)), weights.shape[1])
        per_column = (error * weights).sum(dim=-1) / weights.sum(dim=-1)  # (B, T) or (B, T, V)
        per_step = per_column if per_column.dim() == 2 else per_column.mean(dim=-1)
    terms = {"layout": masked_mean(per_step, mask)}
    if baseline_readout is not None:
        pred = baseline_readout(seq.hidden)
        terms["layout_baseline"] = masked_mean((pred - batch["layout"]).square().mean(dim=-1), mask)
    return terms
