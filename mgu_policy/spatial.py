"""Position-aware image features: coordinate channels and the spatial soft-argmax (keypoints)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def pixel_grid(height: int, width: int, device=None, dtype=torch.float32) -> tuple[torch.Tensor, torch.Tensor]:
    """x and y of every pixel centre, each ``(H, W)``, in [-1, 1] (``align_corners=False``):
    the left edge of the image is x = -1, the top edge y = -1."""
    xs = (torch.arange(width, device=device, dtype=dtype) + 0.5) / width * 2 - 1
    ys = (torch.arange(height, device=device, dtype=dtype) + 0.5) / height * 2 - 1
    return xs.expand(height, width), ys.unsqueeze(1).expand(height, width)


def add_coordinate_channels(images: torch.Tensor) -> torch.Tensor:
    """``(N, C, H, W)`` -> ``(N, C + 2, H, W)``: the pixel's x and y appended (CoordConv)."""
    n, _, h, w = images.shape
    xs, ys = pixel_grid(h, w, images.device, images.dtype)
    coords = torch.stack([xs, ys]).unsqueeze(0).expand(n, 2, h, w)
    return torch.cat([images, coords], dim=1)


def spatial_soft_argmax(maps: torch.Tensor, temperature: torch.Tensor | float = 1.0) -> torch.Tensor:
    """The expected (x, y) of every channel's softmax over its pixels.

    Args:
        maps: ``(N, K, H, W)`` scores.
        temperature: scalar or ``(K,)``; lower is sharper.

    Returns:
        ``(N, 2K)``: x_1, y_1, x_2, y_2, ... in the [-1, 1] coordinates of :func:`pixel_grid`.
    """
    n, k, h, w = maps.shape
    if isinstance(temperature, torch.Tensor) and temperature.dim() == 1:
        temperature = temperature.view(1, k, 1)
    weights = F.softmax(maps.reshape(n, k, h * w) / temperature, dim=-1)  # (N, K, HW)
    xs, ys = pixel_grid(h, w, maps.device, maps.dtype)
    grid = torch.stack([xs.reshape(-1), ys.reshape(-1)], dim=1)  # (HW, 2)
    return (weights @ grid).reshape(n, 2 * k)


class KeypointHead(nn.Module):
    """K keypoints of a feature map: a 3x3 stride-1 convolution to K score maps at the map's
    own resolution, then :func:`spatial_soft_argmax` with one learned temperature per keypoint
    (stored as its log, starting at 1)."""

    def __init__(self, in_channels: int, num_keypoints: int) -> None:
        super().__init__()
        self.scores = nn.Conv2d(in_channels, num_keypoints, 3, 1, 1)
        self.log_temperature = nn.Parameter(torch.zeros(num_keypoints))
        self.num_keypoints = num_keypoints

    def forward(self, feature_map: torch.Tensor) -> torch.Tensor:
        """``(N, C, h, w)`` -> ``(N, 2K)`` keypoint coordinates in [-1, 1]."""
        return spatial_soft_argmax(self.scores(feature_map), self.log_temperature.exp())
