"""Per-view image encoder (3 conv + 3 FC) to a 16-D diagonal Gaussian, and its decoder."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from mgu_policy.spatial import KeypointHead, add_coordinate_channels

ENCODERS = ("paper", "coords", "keypoints")
KERNEL, STRIDE, PADDING = 4, 2, 1
CONV_CHUNK = 256  # frames per convolution call: a chunk's activations stay in the CPU's caches


def conv_grid(height: int, width: int) -> list[tuple[int, int]]:
    """Spatial sizes after each of the three encoder convolutions."""
    sizes = []
    for _ in range(3):
        height = (height + 2 * PADDING - KERNEL) // STRIDE + 1
        width = (width + 2 * PADDING - KERNEL) // STRIDE + 1
        sizes.append((height, width))
    return sizes


def images_to_float(images: torch.Tensor) -> torch.Tensor:
    """uint8 ``(..., H, W, 3)`` -> float ``(..., 3, H, W)`` in [0, 1]."""
    return images.movedim(-1, -3).float().div_(255.0)


def view_gaussian(
    mean: torch.Tensor, raw_var: torch.Tensor, min_variance: float, mean_bound: float = 0.0
) -> tuple[torch.Tensor, torch.Tensor]:
    """A view's mean and variance from its last layer's two halves.

    The variance is softplus(raw_var) + ``min_variance``; the mean is left as it is, or with
    ``mean_bound`` B > 0 becomes B * tanh(mean / B), inside (-B, B).
    """
    if mean_bound > 0:
        mean = mean_bound * torch.tanh(mean / mean_bound)
    return mean, F.softplus(raw_var) + min_variance


class ViewEncoder(nn.Module):
    """One camera's encoder: p(z^n_t | I^n_t, h_{t-1}) = N(mu, v) (Eq. 4).

    The convolutions see only the image, so they run for every time step of a batch in one
    pass (:meth:`features`). The first FC layer takes [features, h_{t-1}]; it is stored as two
    linear maps, one of the features (with the bias, also batched over time) and one of
    h_{t-1} (inside the recurrence), whose sum equals one linear layer on the concatenation.
    The Gaussian's parameters come from :func:`view_gaussian` (variance floor
    ``min_variance``, optional mean bound ``mean_bound``). Convolutions run in channels-last
    memory layout (about 1.8x faster on CPU, same values).

    ``encoder`` picks what the first FC layer sees (:data:`ENCODERS`):

    - ``paper``: the flattened third convolution map (the paper's encoder, bit for bit).
    - ``coords``: the same, with the pixel's x and y appended to the image as two more input
      channels (CoordConv), so the convolutions can tell where they are.
    - ``keypoints``: ``coords`` plus ``num_keypoints`` spatial soft-argmax keypoints
      (:class:`mgu_policy.spatial.KeypointHead`) of the first convolution map, at half the
      image's resolution (24x24 for the 48x48 top view, where a 2 px ball is one cell), their
      (x, y) appended to the flattened features.
    """

    def __init__(
        self,
        image_shape: tuple[int, int],
        channels: tuple[int, int, int],
        fc: tuple[int, int],
        hidden_dim: int,
        latent_dim: int,
        min_variance: float,
        mean_bound: float = 0.0,
        encoder: str = "paper",
        num_keypoints: int = 16,
    ) -> None:
        super().__init__()
        if encoder not in ENCODERS:
            raise ValueError(f"encoder must be one of {ENCODERS}, got {encoder!r}")
        c1, c2, c3 = channels
        in_channels = 3 if encoder == "paper" else 5
        self.conv = nn.Sequential(
            nn.Conv2d(in_channels, c1, KERNEL, STRIDE, PADDING), nn.ReLU(inplace=True),
            nn.Conv2d(c1, c2, KERNEL, STRIDE, PADDING), nn.ReLU(inplace=True),
            nn.Conv2d(c2, c3, KERNEL, STRIDE, PADDING), nn.ReLU(inplace=True),
        ).to(memory_format=torch.channels_last)
        gh, gw = conv_grid(*image_shape)[-1]
        extra = 2 * num_keypoints if encoder == "keypoints" else 0
        self.fc1_features = nn.Linear(c3 * gh * gw + extra, fc[0])
        self.fc1_hidden = nn.Linear(hidden_dim, fc[0], bias=False)
        self.fc2 = nn.Linear(fc[0], fc[1])
        self.fc3 = nn.Linear(fc[1], 2 * latent_dim)
        self.latent_dim = latent_dim
        self.min_variance = min_variance
        self.mean_bound = mean_bound
        self.encoder = encoder
        self.keypoints = KeypointHead(c1, num_keypoints).to(memory_format=torch.channels_last) \
            if encoder == "keypoints" else None

    def feature_maps(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The flattened last convolution map ``(N, h*w*C3)`` and, for ``keypoints``, the
        keypoints ``(N, 2K)`` (else None), of float ``(N, 3, H, W)`` images."""
        if self.encoder != "paper":
            images = add_coordinate_channels(images)
        images = images.contiguous(memory_format=torch.channels_last)
        if self.keypoints is None:
            x = torch.cat([self.conv(chunk) for chunk in images.split(CONV_CHUNK)])
            return x.permute(0, 2, 3, 1).flatten(1), None  # (N, h*w*C3), no copy
        first, rest = self.conv[:2], self.conv[2:]
        maps, points = [], []
        for chunk in images.split(CONV_CHUNK):
            x1 = first(chunk)
            points.append(self.keypoints(x1))
            maps.append(rest(x1))
        return torch.cat(maps).permute(0, 2, 3, 1).flatten(1), torch.cat(points)

    def features(self, images: torch.Tensor) -> torch.Tensor:
        """Image part of the first FC layer for every frame at once.

        Args:
            images: float ``(N, 3, H, W)`` in [0, 1].

        Returns:
            ``(N, fc[0])`` pre-activations still missing the h_{t-1} term.
        """
        flat, points = self.feature_maps(images)
        if points is not None:
            flat = torch.cat([flat, points], dim=1)
        return self.fc1_features(flat)

    def distribution(
        self, features: torch.Tensor, hidden: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and variance ``(B, D)`` each, from one step's features and h_{t-1} ``(B, H)``."""
        x = F.relu(features + self.fc1_hidden(hidden))
        x = F.relu(self.fc2(x))
        mean, raw = self.fc3(x).chunk(2, dim=-1)
        return view_gaussian(mean, raw, self.min_variance, self.mean_bound)


class ViewDecoder(nn.Module):
    """Reconstructs one camera's image from its latent z^n, mirroring :class:`ViewEncoder`."""

    def __init__(
        self, image_shape: tuple[int, int], channels: tuple[int, int, int], latent_dim: int
    ) -> None:
        super().__init__()
        c1, c2, c3 = channels
        self.grid = conv_grid(*image_shape)
        self.output_sizes = [self.grid[1], self.grid[0], tuple(image_shape)]
        gh, gw = self.grid[-1]
        self.fc = nn.Linear(latent_dim, c3 * gh * gw)
        self.deconvs = nn.ModuleList([
            nn.ConvTranspose2d(c3, c2, KERNEL, STRIDE, PADDING),
            nn.ConvTranspose2d(c2, c1, KERNEL, STRIDE, PADDING),
            nn.ConvTranspose2d(c1, 3, KERNEL, STRIDE, PADDING),
        ]).to(memory_format=torch.channels_last)
        self.c3 = c3

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        """``(N, D)`` latents -> ``(N, 3, H, W)`` images in [0, 1]."""
        gh, gw = self.grid[-1]
        x = F.relu(self.fc(latent)).view(-1, gh, gw, self.c3)  # (N, h, w, C3)
        x = x.permute(0, 3, 1, 2)  # (N, C3, h, w), channels-last memory
        for i, (deconv, size) in enumerate(zip(self.deconvs, self.output_sizes, strict=True)):
            x = deconv(x, output_size=list(size))
            x = torch.sigmoid(x) if i == len(self.deconvs) - 1 else F.relu(x)
        return x
