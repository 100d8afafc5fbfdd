"""Every model folder committed under results/ holds its weights, and they load.

A ``best/`` folder with its ``config.json`` but no ``model.safetensors`` (a ``.gitignore`` rule
that keeps the weights out) reads like a committed model and fails only when a user loads it.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from safetensors import safe_open

ROOT = Path(__file__).resolve().parents[1]


def _tracked(pattern: str) -> list[str]:
    try:
        out = subprocess.run(["git", "ls-files", "--", pattern], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: which files are committed is unknown")
    return out.split()


def test_every_committed_model_folder_has_its_weights_tracked():
    configs = _tracked("results/**/best/config.json")
    assert configs, "results/ holds committed models (the README names them)"
    weights = set(_tracked("results/**/best/model.safetensors"))
    missing = [c for c in configs if c.replace("config.json", "model.safetensors") not in weights]
    assert not missing, (f"model folders committed without their weights (a .gitignore rule?): {missing}; "
                         "add a `!/results/.../best/model.safetensors` line to .gitignore and commit them")


def test_every_committed_weights_file_opens():
    for path in _tracked("results/**/best/model.safetensors"):
        with safe_open(str(ROOT / path), framework="pt") as f:
            assert list(f.keys()), f"{path}: no tensors"
