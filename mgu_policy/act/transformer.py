"""The action-chunk transformer: [z, observation tokens] -> encoder -> k queries -> k actions."""

from __future__ import annotations

import torch
from torch import nn

from mgu_policy.act.config import ACTConfig
from mgu_policy.act.cvae import encoder_stack


class ChunkTransformer(nn.Module):
    """ACT's decoder side, minus the backbones.

    The style latent becomes one token that leads the observation tokens through the
    transformer encoder; ``chunk_size`` learned queries then cross-attend the encoder's
    output in a transformer decoder (no causal mask: the whole chunk is read out at once)
    and a linear head maps each query to an action.
    """

    def __init__(self, config: ACTConfig) -> None:
        super().__init__()
        d = config.dim_model
        self.latent_proj = nn.Linear(config.latent_dim, d)
        self.encoder = encoder_stack(config, config.n_encoder_layers)
        layer = nn.TransformerDecoderLayer(
            d, config.n_heads, config.dim_feedforward, config.dropout,
            activation="gelu", batch_first=True, norm_first=True)
        self.decoder = nn.TransformerDecoder(layer, config.n_decoder_layers,
                                             norm=nn.LayerNorm(d))
        self.queries = nn.Parameter(torch.randn(config.chunk_size, d) * 0.02)
        self.head = nn.Linear(d, config.action_dim)

    def forward(self, z: torch.Tensor, tokens: torch.Tensor) -> torch.Tensor:
        """Predict a chunk.

        Args:
            z: ``(N, latent_dim)`` style latent (zeros at test time).
            tokens: ``(N, L, dim_model)`` observation tokens with positions added.

        Returns:
            ``(N, chunk_size, action_dim)`` normalised actions.
        """
        n = tokens.shape[0]
        latent = self.latent_proj(z).unsqueeze(1)  # (N, 1, D)
        memory = self.encoder(torch.cat([latent, tokens], dim=1))  # (N, L+1, D)
        out = self.decoder(self.queries.expand(n, -1, -1), memory)  # (N, k, D)
        return self.head(out)
