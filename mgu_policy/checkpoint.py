"""Save and load a policy as ``config.json`` + ``model.safetensors`` in one folder."""

from __future__ import annotations

import os
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file
from safetensors.torch import save as safetensors_bytes

from mgu_policy.files import atomic_write
from mgu_policy.mgu.config import save_config
from mgu_policy.policy import Policy
from mgu_policy.registry import load_config

CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.safetensors"


def save(policy: Policy, run_dir: str | os.PathLike) -> Path:
    """Write the policy's config and weights (normaliser buffers included) into ``run_dir``.

    Each file is written under a temporary name and renamed into place, so a crash never
    leaves a half-written file under the final name.

    Returns:
        The folder written.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in policy.state_dict().items()}
    data = safetensors_bytes(state, metadata={"model": str(policy.config.model)})  # what save_file would write
    atomic_write(run_dir / WEIGHTS_FILE, lambda f: f.write(data), binary=True)
    save_config(policy.config, run_dir / CONFIG_FILE)
    return run_dir


def load(run_dir: str | os.PathLike, device: str | torch.device = "cpu") -> Policy:
    """Rebuild a saved policy, in eval mode, on ``device``.

    Raises:
        FileNotFoundError: ``config.json`` or ``model.safetensors`` is missing.
        ValueError: a file is corrupt, or the weights do not fit the config.
    """
    from mgu_policy.variants import build_policy

    run_dir = Path(run_dir)
    config = load_config(run_dir / CONFIG_FILE)
    weights = run_dir / WEIGHTS_FILE
    if not weights.is_file():
        raise FileNotFoundError(f"no weights at {weights}; the checkpoint is incomplete: "
                                "save it again or point at a folder holding both "
                                f"{CONFIG_FILE} and {WEIGHTS_FILE}")
    try:
        state = load_file(weights, device="cpu")
    except (SafetensorError, OSError, ValueError) as err:
        raise ValueError(f"{weights} is corrupt ({err}); retrain, or copy the run's "
                         "last/ or best/ checkpoint again") from err
    policy = build_policy(config)
    policy.fit_buffers(state)
    expected = policy.state_dict()
    missing = sorted(set(expected) - set(state))
    extra = sorted(set(state) - set(expected))
    wrong = sorted(k for k in set(expected) & set(state) if expected[k].shape != state[k].shape)
    if missing or extra or wrong:
        raise ValueError(
            f"{weights} does not match {run_dir / CONFIG_FILE}: missing {missing[:5]}, "
            f"unexpected {extra[:5]}, wrong shape {wrong[:5]}; the two files come from "
            "different models: save the policy again so both are written together"
        )
    policy.load_state_dict(state)
    return policy.to(device).eval()
