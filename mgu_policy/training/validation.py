"""The validation pass of a training run: a split's mean loss terms, per-joint errors and sample statistics."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import torch

from mgu_policy.policy import Policy
from mgu_policy.training.cached_features import feature_batches
from mgu_policy.training.data import EpisodeData, batches
from mgu_policy.training.diagnostics import SamplePool, joint_rmse


@torch.no_grad()
def validate(policy: Policy, data: EpisodeData, batch_size: int, device: torch.device,
             action_names: Sequence[str] = (), features: dict[str, torch.Tensor] | None = None) -> dict[str, float]:
    """Mean loss terms over a split in eval mode (latent means, no augmentation),
    ``rmse_<action name>`` per joint in physical units where the model gives its errors, and
    the model's sample statistics (:data:`mgu_policy.training.diagnostics.EPOCH_STATISTICS`);
    from ``features`` (a frozen encoder's, :mod:`mgu_policy.training.cached_features`) when given."""
    if len(data) == 0:
        return {}
    policy.eval()
    sums: dict[str, float] = defaultdict(float)
    pool = SamplePool()
    source = batches(data, batch_size, device=device) if features is None else feature_batches(data, features, batch_size)
    for batch in source:
        objective = policy.objective(batch)
        weight = len(batch["task"]) / len(data)
        for name, value in {"loss": float(objective.loss.detach()), **objective.metrics}.items():
            sums[name] += value * weight
        pool.add(objective.samples)
    sq_err = pool.pooled("action_sq_err")
    if sq_err is not None and len(sq_err):
        sums.update(joint_rmse(sq_err, policy.action_std.tolist(), action_names))
    return {**sums, **pool.statistics()}
