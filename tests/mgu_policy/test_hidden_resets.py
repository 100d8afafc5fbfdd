"""Forgetting the recurrent state in training (`hidden_reset_prob`): where it resets, that a reset
step acts as a fresh episode would, and that a run with it resumes bit-identical."""

from __future__ import annotations

import pytest
import torch

from mgu_policy.variants import build_policy, make_config
from tests.mgu_policy.synthetic import random_batch


def test_resets_are_drawn_at_their_rate_and_never_before_the_first_step():
    from mgu_policy.training.data import hidden_resets

    mask = torch.ones(200, 60, dtype=torch.bool)
    keep = hidden_resets(mask, 0.1, torch.Generator().manual_seed(0))
    assert keep.shape == mask.shape and (keep[:, 0] == 1).all()
    assert set(keep.unique().tolist()) == {0.0, 1.0}
    assert 0.08 < 1 - keep[:, 1:].mean().item() < 0.12
    assert (hidden_resets(mask, 0.0, torch.Generator().manual_seed(0)) == 1).all()


def test_after_a_reset_the_recurrence_is_that_of_an_episode_starting_there():
    torch.manual_seed(0)
    policy = build_policy(make_config("proposed", sample_latents=False)).eval()
    batch = random_batch(b=2, t=10)
    keep = torch.ones(2, 10)
    keep[:, 6] = 0.0
    _, reset = policy.sequence({**batch, "hidden_keep": keep}, sample=False)
    _, whole = policy.sequence(batch, sample=False)
    tail = {k: (v[:, 6:] if torch.is_tensor(v) and v.dim() >= 2 and v.shape[1] == 10 else v) for k, v in batch.items()}
    tail["images"] = {cam: x[:, 6:] for cam, x in batch["images"].items()}
    _, fresh = policy.sequence(tail, sample=False)
    assert torch.allclose(reset.hidden[:, 6:], fresh.hidden, atol=1e-6)
    assert torch.equal(reset.hidden[:, :6], whole.hidden[:, :6])
    assert not torch.allclose(reset.hidden[:, 6:], whole.hidden[:, 6:])


def test_a_reset_probability_outside_zero_to_one_is_refused():
    with pytest.raises(ValueError, match="hidden_reset_prob"):
        make_config("proposed", hidden_reset_prob=1.0)
    with pytest.raises(ValueError, match="hidden_reset_prob"):
        make_config("proposed", hidden_reset_prob=-0.1)


def test_training_with_resets_on_cached_features_resumes_bit_identical(tiny_dataset, tmp_path, monkeypatch):
    from safetensors.torch import load_file

    from mgu_policy.training.loop import train
    from tests.mgu_policy.synthetic import SMALL_ARCH
    from tests.mgu_policy.test_aiming import crash_then_resume
    from tests.mgu_policy.test_cached_features import FROZEN

    overrides = {**SMALL_ARCH, **FROZEN, "hidden_reset_prob": 0.2}

    def run(out):
        return train(tiny_dataset, "proposed", out, epochs=4, overrides=overrides, progress=False)

    run(tmp_path / "straight")
    crash_then_resume(monkeypatch, lambda: run(tmp_path / "crashed"))
    straight = load_file(tmp_path / "straight/last/model.safetensors")
    resumed = load_file(tmp_path / "crashed/last/model.safetensors")
    assert all(torch.equal(straight[k], resumed[k]) for k in straight)
    without = tmp_path / "without"
    train(tiny_dataset, "proposed", without, epochs=4, overrides={**SMALL_ARCH, **FROZEN}, progress=False)
    plain = load_file(without / "last/model.safetensors")
    assert any(not torch.equal(straight[k], plain[k]) for k in straight)  # the resets change what is learnt
