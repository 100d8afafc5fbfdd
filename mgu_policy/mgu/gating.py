"""View fusion: the multi-view gating unit (MGU), a uniform gate, and concatenation."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def fuse(
    weights: torch.Tensor, means: torch.Tensor, variances: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Fused Gaussian of Eqs. (8)-(9): mean = sum_n w^n * mu^n, variance = sum_n w^n * v^n.

    Args:
        weights: ``(B, V, D)`` gate weights (or ``(B, V, 1)``), summing to 1 over views.
        means: ``(B, V, D)`` per-view means.
        variances: ``(B, V, D)`` per-view variances.

    Returns:
        The fused mean and variance, ``(B, D)`` each.
    """
    return (weights * means).sum(dim=1), (weights * variances).sum(dim=1)


def renormalise(weights: torch.Tensor, present: torch.Tensor) -> torch.Tensor:
    """Zero the weights of missing views and rescale the rest to sum to 1 over views.

    Used at inference when ``missing_view == "renormalise"``; the default strategy,
    ``"blank"``, instead feeds the encoder an all-zero frame (as in the occlusion augmentation)
    and keeps the gate as computed.

    Args:
        weights: ``(B, V, D)`` gate weights.
        present: bool ``(B, V)``, True where the camera delivered a frame.

    Returns:
        ``(B, V, D)`` weights; a row with no view present keeps its original weights.
    """
    kept = weights * present.unsqueeze(-1).to(weights.dtype)
    total = kept.sum(dim=1, keepdim=True)
    none_present = ~present.any(dim=1)
    renormalised = kept / total.clamp_min(torch.finfo(weights.dtype).tiny)
    return torch.where(none_present[:, None, None], weights, renormalised)


class MGUGate(nn.Module):
    """The multi-view gating unit (Eqs. 6-7): per-view, per-dimension weights.

    u_t = MLP([z^1..z^N, h_{t-1}]) has N x D outputs; softmax across views for each
    dimension gives sigma^n_t[d].
    """

    def __init__(self, num_views: int, latent_dim: int, hidden_dim: int, gate_hidden: int):
        super().__init__()
        self.num_views, self.latent_dim = num_views, latent_dim
        self.mlp = nn.Sequential(
            nn.Linear(num_views * latent_dim + hidden_dim, gate_hidden),
            nn.ReLU(),
            nn.Linear(gate_hidden, num_views * self.logits_per_view),
        )

    @property
    def logits_per_view(self) -> int:
        return self.latent_dim

    def forward(self, latents: torch.Tensor, hidden: torch.Tensor) -> torch.Tensor:
        """Gate weights ``(B, V, D)`` from latents ``(B, V, D)`` and h_{t-1} ``(B, H)``."""
        x = torch.cat([latents.flatten(1), hidden], dim=-1)  # (B, V*D + H)
        logits = self.mlp(x).view(-1, self.num_views, self.logits_per_view)  # (B, V, D or 1)
        return F.softmax(logits, dim=1).expand(-1, -1, self.latent_dim)


class UniformGate(MGUGate):
    """Ablation `uniform_kl`: one scalar weight per view, shared by all latent dimensions.

    Same inputs and MLP as :class:`MGUGate`, but N logits; softmax across views.
    """

    @property
    def logits_per_view(self) -> int:
        return 1


class ConcatFusion(nn.Module):
    """Ablation `concat_kl`: no gate; the GRU receives [z^1..z^N] concatenated.

    For the KL term the fused distribution is the equal-weight average, so it reports
    weights of 1/N for every view and dimension.
    """

    def __init__(self, num_views: int, latent_dim: int, hidden_dim: int, gate_hidden: int):
        super().__init__()
        self.num_views, self.latent_dim = num_views, latent_dim

    def forward(self, latents: torch.Tensor, hidden: torch.Tensor) -> torch.Tensor:
        """Equal weights ``(B, V, D)``; the arguments only set batch size, dtype and device."""
        return latents.new_full(latents.shape, 1.0 / self.num_views)


GATES: dict[str, type[nn.Module]] = {"mgu": MGUGate, "uniform": UniformGate, "concat": ConcatFusion}


def make_gate(
    fusion: str, num_views: int, latent_dim: int, hidden_dim: int, gate_hidden: int
) -> nn.Module:
    """The fusion module named by ``MGUConfig.fusion``."""
    if fusion not in GATES:
        raise ValueError(f"fusion must be one of {sorted(GATES)}, got {fusion!r}")
    return GATES[fusion](num_views, latent_dim, hidden_dim, gate_hidden)
