"""A small residual CNN that turns one camera's image into a grid of feature vectors."""

from __future__ import annotations

import torch
from torch import nn

from mgu_policy.spatial import add_coordinate_channels

IMAGE_MEAN = 0.5
IMAGE_STD = 0.25


def _norm(channels: int) -> nn.GroupNorm:
    # GroupNorm, not BatchNorm: the statistics do not depend on the batch, so a policy that
    # runs one frame at a time behaves exactly as it did in training.
    return nn.GroupNorm(min(8, channels), channels)


class ResidualBlock(nn.Module):
    """Two 3x3 convolutions with an identity shortcut (pre-activation style)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.body = nn.Sequential(
            _norm(channels),
            nn.ReLU(),
            nn.Conv2d(channels, channels, 3, padding=1, bias=False),
            _norm(channels),
            nn.ReLU(),
            nn.Conv2d(channels, channels, 3, padding=1, bias=False),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.body(x)


class ConvBackbone(nn.Module):
    """One camera's encoder: uint8 HWC images in, a (C, H/2^s, W/2^s) feature map out.

    Each stage halves the resolution with a strided 3x3 convolution and refines with
    ``blocks_per_stage`` residual blocks, so three stages turn a 48x64 image into a 6x8 grid.
    With ``coords`` the normalised image gets the pixel's x and y as two more input channels.
    """

    def __init__(self, channels: tuple[int, ...], blocks_per_stage: int = 1, coords: bool = False) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        in_channels = 5 if coords else 3
        self.coords = coords
        self.first_stage_layers = 1 + blocks_per_stage
        for out_channels in channels:
            layers.append(nn.Conv2d(in_channels, out_channels, 3, stride=2, padding=1))
            layers.extend(ResidualBlock(out_channels) for _ in range(blocks_per_stage))
            in_channels = out_channels
        layers.extend([_norm(in_channels), nn.ReLU()])
        self.net = nn.Sequential(*layers)
        self.out_channels = in_channels
        self.num_stages = len(channels)

    def feature_shape(self, height: int, width: int) -> tuple[int, int]:
        """Height and width of the feature map for an input image of this size."""
        h, w = height, width
        for _ in range(self.num_stages):
            h, w = (h + 1) // 2, (w + 1) // 2
        return h, w

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """Encode images.

        Args:
            images: uint8 ``(N, H, W, 3)``.

        Returns:
            float ``(N, C, h, w)`` feature maps.
        """
        return self.forward_with_first_stage(images)[0]

    def forward_with_first_stage(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """:meth:`forward`, and the first stage's map ``(N, channels[0], H/2, W/2)`` too."""
        x = images.permute(0, 3, 1, 2).float()  # (N, 3, H, W)
        x = (x / 255.0 - IMAGE_MEAN) / IMAGE_STD
        if self.coords:
            x = add_coordinate_channels(x)
        first = self.net[:self.first_stage_layers](x)
        return self.net[self.first_stage_layers:](first), first
