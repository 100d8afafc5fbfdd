"""Truncated training windows (`train_window`): what a window keeps, and that its loss is the episode's."""

from __future__ import annotations

import pytest
import torch

from mgu_policy.variants import build_policy, make_config
from tests.mgu_policy.synthetic import random_batch


def test_windows_as_long_as_the_episode_give_the_full_episode_loss():
    from mgu_policy.training.data import crop_windows

    torch.manual_seed(0)
    policy = build_policy(make_config("proposed", sample_latents=False)).eval()
    batch = random_batch(t=8)
    cut = crop_windows(batch, 8, 4, torch.Generator().manual_seed(0))
    assert cut is batch
    assert policy.objective(cut).loss.item() == policy.objective(batch).loss.item()


def test_a_window_with_its_whole_history_as_warm_up_gives_the_episodes_loss_on_those_steps():
    """Truncation changes what is back-propagated, not the values: with a warm-up reaching the
    episode's start, the window's loss equals the full pass's loss on the same steps."""
    from mgu_policy.training.data import crop_windows

    torch.manual_seed(0)
    policy = build_policy(make_config("proposed", sample_latents=False, future_offset=1)).eval()
    batch = random_batch(t=10)
    cut = crop_windows(batch, 4, 100, torch.Generator().manual_seed(2))
    starts = [int(m.nonzero()[0]) for m in cut["mask"]]  # warm-up steps before the first real one = the start
    full_mask = torch.zeros_like(batch["mask"])
    for i, s in enumerate(starts):
        full_mask[i, s:s + 4] = True
        assert torch.equal(cut["action"][i, s:s + 4], batch["action"][i, s:s + 4])
    assert any(s > 0 for s in starts)
    reference = policy.objective({**batch, "mask": full_mask}).metrics["action"]
    assert policy.objective(cut).metrics["action"] == pytest.approx(reference, rel=1e-5)


def test_short_warm_up_marks_its_steps_without_a_loss_and_pads_to_the_longest_cut():
    from mgu_policy.training.data import crop_windows

    batch = random_batch(b=3, t=20)
    cut = crop_windows(batch, 5, 3, torch.Generator().manual_seed(4))
    assert cut["images"]["top"].shape[:2] == cut["mask"].shape == cut["layout"].shape[:2]
    assert cut["mask"].shape[1] <= 8 and (cut["mask"].sum(dim=1) == 5).all()
    for i in range(3):  # the first real step is the window's start: its frame matches the source
        first = int(cut["mask"][i].nonzero()[0])
        src = [s for s in range(20) if torch.equal(batch["images"]["top"][i, s], cut["images"]["top"][i, first])]
        assert src and torch.equal(cut["action"][i, first], batch["action"][i, src[0]])
