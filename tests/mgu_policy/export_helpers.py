"""Small untrained policies saved and exported, and random observations, for the export tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from mgu_policy import checkpoint
from mgu_policy.export.writer import export
from mgu_policy.variants import build_policy, make_config

# Means inside the joint ranges and small stds: an untrained head's outputs stay in range.
STATS_MEAN = np.array([0.1, -0.5, 0.8, 1.0, 0.026], np.float32)
STATS_STD = np.array([0.3, 0.2, 0.25, 0.3, 0.003], np.float32)


def make_export(variant: str, root: Path, seed: int = 0, mean=None, std=None,
                **overrides) -> tuple[Path, Path]:
    torch.manual_seed(seed)
    policy = build_policy(make_config(variant, **overrides))
    rng = np.random.default_rng(seed)
    if mean is None:
        mean = STATS_MEAN + (STATS_STD * rng.uniform(-0.5, 0.5, 5)).astype(np.float32)
    std = STATS_STD * rng.uniform(0.8, 1.2, 5).astype(np.float32) if std is None else std
    policy.set_action_stats(mean, std)
    ckpt = checkpoint.save(policy, root / "ckpt")
    return ckpt, export(ckpt, root / "export")


def random_images(shapes: dict[str, tuple[int, int]], rng: np.random.Generator) -> dict:
    return {cam: rng.integers(0, 256, size=(h, w, 3), dtype=np.uint8)
            for cam, (h, w) in shapes.items()}


SMALL_MGU = {"image_shapes": {"top": (16, 16), "side": (16, 20), "hand": (16, 20)},
             "encoder_channels": (4, 8, 8), "encoder_fc": (32, 16), "gate_hidden": 16,
             "gru_hidden": 16, "head_hidden": 16, "crop_max_px": 1}
SMALL_ACT = {"image_shapes": {"top": (32, 32), "side": (32, 48), "hand": (32, 48)},
             "backbone_channels": (8, 8, 8, 8), "dim_model": 32, "n_heads": 4,
             "dim_feedforward": 64, "n_encoder_layers": 1, "n_decoder_layers": 1,
             "n_vae_encoder_layers": 1, "chunk_size": 5, "crop_max_px": 1}


def assert_step_clock_export_parity(policy, root: Path) -> None:
    """Export ``policy`` (one with an ``action_baseline``): its graph takes the step index, matches
    PyTorch over 15 steps, and the torch-free runtime matches it over a 60-step rollout."""
    import json

    from mgu_policy.export.writer import PARITY_TOL, verify_parity
    from tests.mgu_policy.test_runtime import TOL, rollout_parity

    ckpt = checkpoint.save(policy, root / "ckpt")
    out = export(ckpt, root / "export")
    inputs = json.loads((out / "deploy.json").read_text())["onnx"]["inputs"]
    assert {"name": "step", "dtype": "int64", "shape": []} in inputs
    assert verify_parity(checkpoint.load(ckpt), out / "policy.onnx", steps=15) <= PARITY_TOL
    worst, worst_telemetry = rollout_parity(ckpt, out)
    assert worst <= TOL and worst_telemetry <= TOL
