"""The ONNX graphs of one control step: a GRU cell of plain matmuls, the MGU step, the ACT chunk.

The GRU is written out as matrix products so the exported graph holds no ONNX ``GRU`` node,
whose ``linear_before_reset`` attribute exporters have got wrong (see :mod:`mgu_policy.export.writer`).
"""

from __future__ import annotations

import copy
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from mgu_policy.registry import model_kind


class MatmulGRUCell(nn.Module):
    """:class:`torch.nn.GRUCell`'s equations with plain matrix products, for export.

    PyTorch's gate order (r, z, n) and its reset placement, applied to the hidden-side linear
    map including its bias (ONNX ``linear_before_reset=1``)::

        r = sigmoid(W_ir x + b_ir + W_hr h + b_hr)
        z = sigmoid(W_iz x + b_iz + W_hz h + b_hz)
        n = tanh(W_in x + b_in + r * (W_hn h + b_hn))
        h' = (1 - z) * n + z * h
    """

    def __init__(self, cell: nn.GRUCell) -> None:
        super().__init__()
        self.register_buffer("weight_ih", cell.weight_ih.detach().clone())
        self.register_buffer("weight_hh", cell.weight_hh.detach().clone())
        zeros = torch.zeros(3 * cell.hidden_size, dtype=cell.weight_ih.dtype)
        self.register_buffer("bias_ih", zeros if cell.bias_ih is None
                             else cell.bias_ih.detach().clone())
        self.register_buffer("bias_hh", zeros.clone() if cell.bias_hh is None
                             else cell.bias_hh.detach().clone())

    def forward(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        i_r, i_z, i_n = F.linear(x, self.weight_ih, self.bias_ih).chunk(3, dim=-1)
        h_r, h_z, h_n = F.linear(h, self.weight_hh, self.bias_hh).chunk(3, dim=-1)
        r = torch.sigmoid(i_r + h_r)
        z = torch.sigmoid(i_z + h_z)
        n = torch.tanh(i_n + r * h_n)
        return (1.0 - z) * n + z * h


def _image_to_float(image: torch.Tensor) -> torch.Tensor:
    """:func:`mgu_policy.mgu.encoders.images_to_float` for one ``(H, W, 3)`` frame, with explicit
    axes (``movedim(-1, -3)`` exports a negative ``perm`` that onnxruntime rejects)."""
    return image.permute(2, 0, 1).float() / 255.0


class MGUStepGraph(nn.Module):
    """One MGU-family control step, batch-free, as exported (see the module docstring).

    It reuses :meth:`MGUPolicy.step` on a copy of the policy whose GRU cell is a
    :class:`MatmulGRUCell`, so the exported arithmetic is the model's own.
    """

    def __init__(self, policy: nn.Module) -> None:
        super().__init__()
        self.policy = copy.deepcopy(policy).eval()
        self.policy.gru = MatmulGRUCell(policy.gru)
        self.cameras = tuple(policy.config.camera_names)
        self.renormalise = policy.config.missing_view == "renormalise"
        self.counts_steps = counts_steps(policy.config)

    def forward(self, *inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        p, v = self.policy, len(self.cameras)
        images, onehot, hidden = inputs[:v], inputs[v], inputs[v + 1]
        present = inputs[v + 2].unsqueeze(0) if self.renormalise else None
        step = inputs[-1].reshape(1) if self.counts_steps else None
        features = [enc.features(_image_to_float(img).unsqueeze(0))
                    for enc, img in zip(p.encoders.values(), images, strict=True)]
        s = p.step(features, hidden.unsqueeze(0), onehot.unsqueeze(0), sample=False,
                   present=present)
        task = onehot.unsqueeze(0).argmax(dim=-1) if self.counts_steps else None
        command = p.command(s.hidden, task, step)[0]
        return command, s.hidden[0], s.weights[0]


class ACTChunkGraph(nn.Module):
    """ACT's chunk predictor, batch-free, de-normalised: images + task one-hot -> (k, A)."""

    def __init__(self, policy: nn.Module) -> None:
        super().__init__()
        self.policy = policy.eval()
        self.cameras = tuple(policy.config.camera_names)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        p, v = self.policy, len(self.cameras)
        images = {cam: img.unsqueeze(0) for cam, img in zip(self.cameras, inputs[:v], strict=True)}
        task = inputs[v].unsqueeze(0).argmax(dim=-1)  # the runtime always feeds a one-hot
        chunk = p.predict_chunk(images, task)[0]  # (k, A) normalised
        return chunk * p.action_std + p.action_mean


def counts_steps(config: Any) -> bool:
    """Whether the graph takes the episode's step index (``step``, int64 scalar): MGU-family
    policies with an ``action_baseline``, whose command adds the task's mean at that step."""
    return model_kind(config.model).recurrent and getattr(config, "action_baseline", "none") != "none"


def io_spec(config: Any) -> tuple[list[dict], list[dict]]:
    """Names, dtypes and shapes of the graph's inputs and outputs."""
    inputs = [{"name": cam, "dtype": "uint8", "shape": [*config.image_shapes[cam], 3]}
              for cam in config.camera_names]
    inputs.append({"name": "task", "dtype": "float32", "shape": [config.num_tasks]})
    if model_kind(config.model).recurrent:
        inputs.append({"name": "h", "dtype": "float32", "shape": [config.gru_hidden]})
        if config.missing_view == "renormalise":
            inputs.append({"name": "present", "dtype": "bool",
                           "shape": [len(config.camera_names)]})
        if counts_steps(config):
            inputs.append({"name": "step", "dtype": "int64", "shape": []})
        outputs = [
            {"name": "command", "dtype": "float32", "shape": [config.action_dim]},
            {"name": "h_next", "dtype": "float32", "shape": [config.gru_hidden]},
            {"name": "gate_weights", "dtype": "float32",
             "shape": [len(config.camera_names), config.latent_dim]},
        ]
    else:
        outputs = [{"name": "chunk", "dtype": "float32",
                    "shape": [config.chunk_size, config.action_dim]}]
    return inputs, outputs
