"""Observation tokens: per-camera feature maps with the task one-hot, projected and positioned."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from mgu_policy.act.backbone import ConvBackbone
from mgu_policy.act.config import ACTConfig
from mgu_policy.spatial import KeypointHead


class ObservationTokens(nn.Module):
    """Images and task index -> a sequence of ``dim_model`` tokens for the transformer encoder.

    Every camera has its own :class:`ConvBackbone` (no weight sharing across views). Each cell
    of a camera's feature map becomes one token; with ``task_conditioning`` "concat" or "both"
    the task one-hot is concatenated to the cell's features before the per-camera linear
    projection (the paper's §V-A), and with "token" or "both" a learned task token leads the
    sequence. Positions are learned: row + column + camera embeddings, summed. With
    ``encoder="keypoints"`` each camera also gives ``num_keypoints`` tokens, one per
    soft-argmax keypoint of its first stage map: its (x, y) projected to ``dim_model``, plus a
    learned embedding of the keypoint's index and the camera's.
    """

    def __init__(self, config: ACTConfig) -> None:
        super().__init__()
        self.config = config
        d = config.dim_model
        self.concat_task = config.task_conditioning in ("concat", "both")
        self.task_token = config.task_conditioning in ("token", "both")
        self.backbones = nn.ModuleDict(
            {cam: ConvBackbone(config.backbone_channels, config.backbone_blocks,
                               coords=config.encoder != "paper")
             for cam in config.camera_names})
        extra = config.num_tasks if self.concat_task else 0
        self.projections = nn.ModuleDict(
            {cam: nn.Linear(self.backbones[cam].out_channels + extra, d)
             for cam in config.camera_names})
        self.grid = {cam: self.backbones[cam].feature_shape(*config.image_shapes[cam])
                     for cam in config.camera_names}
        max_h = max(h for h, _ in self.grid.values())
        max_w = max(w for _, w in self.grid.values())
        self.row_embed = nn.Parameter(torch.randn(max_h, d) * 0.02)
        self.col_embed = nn.Parameter(torch.randn(max_w, d) * 0.02)
        self.cam_embed = nn.Parameter(torch.randn(len(config.camera_names), d) * 0.02)
        if self.task_token:
            self.task_embed = nn.Linear(config.num_tasks, d)
        self.keypoints = None
        if config.encoder == "keypoints":
            k = config.num_keypoints
            self.keypoints = nn.ModuleDict({cam: KeypointHead(config.backbone_channels[0], k)
                                            for cam in config.camera_names})
            self.keypoint_projection = nn.Linear(2, d)
            self.keypoint_embed = nn.Parameter(torch.randn(k, d) * 0.02)

    @property
    def num_tokens(self) -> int:
        per_camera = self.config.num_keypoints if self.keypoints is not None else 0
        return (sum(h * w + per_camera for h, w in self.grid.values()) + int(self.task_token))

    def forward(self, images: dict[str, torch.Tensor], task: torch.Tensor) -> torch.Tensor:
        """Tokenise one observation per sample.

        Args:
            images: ``{camera: uint8 (N, H, W, 3)}`` for every configured camera.
            task: int64 ``(N,)`` task indices.

        Returns:
            ``(N, L, dim_model)`` tokens, positional embeddings already added.
        """
        onehot = F.one_hot(task, self.config.num_tasks).float()  # (N, K)
        tokens = []
        if self.task_token:
            tokens.append(self.task_embed(onehot).unsqueeze(1))  # (N, 1, D)
        for i, cam in enumerate(self.config.camera_names):
            fmap, first = self.backbones[cam].forward_with_first_stage(images[cam])  # (N, C, h, w)
            n, _, h, w = fmap.shape
            feats = fmap.flatten(2).transpose(1, 2)  # (N, h*w, C)
            if self.concat_task:
                feats = torch.cat([feats, onehot.unsqueeze(1).expand(n, h * w, -1)], dim=-1)
            pos = (self.row_embed[:h, None, :] + self.col_embed[None, :w, :]).reshape(h * w, -1)
            tokens.append(self.projections[cam](feats) + pos + self.cam_embed[i])
            if self.keypoints is not None:
                points = self.keypoints[cam](first).view(n, -1, 2)  # (N, K, 2)
                tokens.append(self.keypoint_projection(points) + self.keypoint_embed + self.cam_embed[i])
        return torch.cat(tokens, dim=1)
