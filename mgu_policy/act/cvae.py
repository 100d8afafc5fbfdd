"""The CVAE style encoder: an action chunk -> a Gaussian over the 32-D style latent z."""

from __future__ import annotations

import torch
from torch import nn

from mgu_policy.act.config import ACTConfig


def encoder_stack(config: ACTConfig, num_layers: int) -> nn.TransformerEncoder:
    """A pre-norm transformer encoder with the config's width, heads and dropout."""
    layer = nn.TransformerEncoderLayer(
        config.dim_model, config.n_heads, config.dim_feedforward, config.dropout,
        activation="gelu", batch_first=True, norm_first=True)
    return nn.TransformerEncoder(layer, num_layers, norm=nn.LayerNorm(config.dim_model),
                                 enable_nested_tensor=False)


class StyleEncoder(nn.Module):
    """q(z | a[t:t+k]): a transformer over [CLS, a_t, ..., a_{t+k-1}] read out at CLS.

    Padded steps (past the episode's end) are hidden from attention by a key padding mask.
    Used in training only; at test time the decoder gets z = 0, the prior's mean.
    """

    def __init__(self, config: ACTConfig) -> None:
        super().__init__()
        d = config.dim_model
        self.cls = nn.Parameter(torch.randn(d) * 0.02)
        self.action_proj = nn.Linear(config.action_dim, d)
        self.pos = nn.Parameter(torch.randn(config.chunk_size + 1, d) * 0.02)
        self.encoder = encoder_stack(config, config.n_vae_encoder_layers)
        self.head = nn.Linear(d, 2 * config.latent_dim)

    def forward(self, actions: torch.Tensor, valid: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Posterior parameters.

        Args:
            actions: ``(N, k, A)`` normalised target chunk.
            valid: bool ``(N, k)``, True for real steps.

        Returns:
            ``mu`` and ``logvar``, each ``(N, latent_dim)``.
        """
        n = actions.shape[0]
        x = torch.cat([self.cls.expand(n, 1, -1), self.action_proj(actions)], dim=1)
        x = x + self.pos  # (N, k+1, D)
        pad = torch.cat([valid.new_zeros(n, 1), ~valid], dim=1)  # (N, k+1), True = ignore
        h = self.encoder(x, src_key_padding_mask=pad)
        mu, logvar = self.head(h[:, 0]).chunk(2, dim=-1)
        return mu, logvar


def kl_to_standard_normal(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, exp(logvar)) || N(0, I)), summed over latent dims, averaged over samples."""
    return (0.5 * (mu.pow(2) + logvar.exp() - 1.0 - logvar)).sum(-1).mean()
