"""Fixtures shared by the mgu_policy tests."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from mgu_policy.training.data import read_meta
from tests.mgu_policy.synthetic import write_dataset


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """5 tasks x (3 train + 1 val) episodes of 12 steps, small images."""
    return write_dataset(tmp_path_factory.mktemp("data") / "tiny")


@pytest.fixture(scope="session")
def tiny_meta(tiny_dataset):
    return read_meta(tiny_dataset)


@pytest.fixture(scope="session")
def exported(tmp_path_factory):
    """``exported(variant, **overrides) -> (checkpoint_dir, export_dir)``, built once per
    session: an untrained policy with random action stats (within the joint limits, so the
    runtime's clipping stays idle), saved and exported."""
    from tests.mgu_policy.export_helpers import make_export

    cache: dict = {}

    def build(variant: str, **overrides):
        key = repr((variant, sorted(overrides.items())))
        if key not in cache:
            root = tmp_path_factory.mktemp(f"export_{variant}")
            cache[key] = make_export(variant, root, **overrides)
        return cache[key]

    return build
