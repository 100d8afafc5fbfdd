"""A run's training and validation splits as the loop trains on them: normalised, weighted, with layout targets."""

from __future__ import annotations

import os
from typing import Any

import torch

from mgu_policy.training.data import EpisodeData, LayoutFn, action_stats, layout_stats, load_split
from mgu_policy.training.weighting import keyframe_weights, step_weights


def prepared_splits(data_dir: str | os.PathLike, config: Any,
                    layout_fn: LayoutFn | None) -> tuple[EpisodeData, EpisodeData, torch.Tensor, torch.Tensor]:
    """(train, val, action mean, action std): both splits read, their actions normalised by the
    training split's statistics (``config.action_normalisation``), weighted as
    ``config.step_weighting`` says, and with standardised layout targets when
    ``config.layout_weight`` > 0.

    Raises:
        ValueError: no training episodes; layout targets asked for without ``layout_fn``, or of
            another size than ``config.layout_dim``.
    """
    wants_layout = getattr(config, "layout_weight", 0.0) > 0
    if wants_layout and layout_fn is None:
        raise ValueError("layout_weight > 0 needs layout targets: pass layout_fn (`mgu train` "
                         "passes the kitchen's, read from the episodes' simulator state)")
    fn = layout_fn if wants_layout else None
    train_data = load_split(data_dir, "train", layout_fn=fn)
    val_data = load_split(data_dir, "val", layout_fn=fn)
    if len(train_data) == 0:
        raise ValueError(f"{data_dir} has no episodes with split 'train'")
    mean, std = action_stats(train_data, config.action_normalisation)
    train_data, val_data = train_data.normalised(mean, std), val_data.normalised(mean, std)
    weighting = getattr(config, "step_weighting", "none")
    if weighting == "per_step":
        table = step_weights(train_data, config.num_tasks, config.step_weight_floor)
        train_data, val_data = train_data.with_weights(table), val_data.with_weights(table)
    elif weighting == "keyframe":
        train_data = train_data.with_entry_weights(keyframe_weights(train_data, config.step_weight_floor))
        val_data = val_data.with_entry_weights(keyframe_weights(val_data, config.step_weight_floor))
    if wants_layout:
        if train_data.layout.shape[-1] != config.layout_dim:
            raise ValueError(f"the layout targets have {train_data.layout.shape[-1]} numbers, the "
                             f"config's layout_dim is {config.layout_dim}; --set layout_dim="
                             f"{train_data.layout.shape[-1]}")
        layout_mean, layout_std = layout_stats(train_data)
        train_data = train_data.with_layout(layout_mean, layout_std)
        val_data = val_data.with_layout(layout_mean, layout_std)
    return train_data, val_data, mean, std
