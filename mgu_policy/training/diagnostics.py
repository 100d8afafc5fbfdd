"""What the training loop logs per epoch besides the loss: statistics of per-sample values,
the gradient each loss term puts on the encoders, and the per-joint error in physical units."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Sequence

import numpy as np
import torch

# a sample pooled over an epoch -> the statistics of it that metrics.jsonl records
EPOCH_STATISTICS: dict[str, dict[str, Callable[[np.ndarray], float]]] = {
    "kl_raw": {"kl_raw_median": np.median, "kl_raw_p10": lambda x: np.quantile(x, 0.1)},
    "kl_below_alpha": {"kl_below_alpha_fraction": np.mean},
    "view_var": {"view_var_median": np.median},
    "view_gap": {"view_gap_median": np.median},
    "view_gap_relative": {"view_gap_relative_median": np.median},
}


class SamplePool:
    """Collects :attr:`mgu_policy.policy.Objective.samples` over the batches of an epoch."""

    def __init__(self) -> None:
        self._values: dict[str, list[torch.Tensor]] = defaultdict(list)

    def add(self, samples: dict[str, torch.Tensor]) -> None:
        for name, value in samples.items():
            self._values[name].append(value.detach())

    def pooled(self, name: str) -> np.ndarray | None:
        """Every value of ``name`` so far, concatenated along the first axis (float64)."""
        if not self._values.get(name):
            return None
        return torch.cat(self._values[name]).double().cpu().numpy()

    def statistics(self) -> dict[str, float]:
        """The :data:`EPOCH_STATISTICS` of every sample that was seen and is not empty."""
        out = {}
        for name, stats in EPOCH_STATISTICS.items():
            values = self.pooled(name)
            if values is not None and values.size:
                out.update({key: float(stat(values)) for key, stat in stats.items()})
        return out


def joint_rmse(sq_err: np.ndarray, std: Sequence[float],
               names: Sequence[str]) -> dict[str, float]:
    """Per-joint RMSE in the data's physical units, ``{"rmse_<name>": value}``.

    Args:
        sq_err: ``(N, A)`` squared errors in normalised units (a / std after centring).
        std: the normaliser's per-joint std, so that RMSE_physical = RMSE_normalised * std.
        names: one per joint (``rmse_0``, ``rmse_1``, ... when their count is not A).
    """
    rmse = np.sqrt(sq_err.mean(axis=0)) * np.asarray(std, dtype=np.float64)
    if len(names) != len(rmse):
        names = [str(i) for i in range(len(rmse))]
    return {f"rmse_{name}": float(value) for name, value in zip(names, rmse, strict=True)}


def term_grad_norms(parts: dict[str, torch.Tensor],
                    params: Sequence[torch.nn.Parameter]) -> dict[str, float]:
    """The L2 norm, over all of ``params``, of the gradient of each loss term.

    The graph is kept (``retain_graph``) for the backward pass of the whole loss that
    follows; ``.grad`` is left untouched and no random number is drawn.

    Returns:
        ``{"grad_norm_encoder_<term>": norm}``; 0.0 for a term that does not reach ``params``.
    """
    out = {}
    for name, part in parts.items():
        grads = (torch.autograd.grad(part, params, retain_graph=True, allow_unused=True)
                 if part.requires_grad else [None] * len(params))
        squares = [g.double().square().sum() for g in grads if g is not None]
        out[f"grad_norm_encoder_{name}"] = float(torch.stack(squares).sum().sqrt()) if squares else 0.0
    return out
