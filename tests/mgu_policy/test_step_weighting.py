"""Step weighting (`step_weighting`): per-step and keyframe weights, and how they enter the loss."""

from __future__ import annotations

import json

import pytest
import torch

from mgu_policy.training.loop import train
from tests.mgu_policy.synthetic import SMALL_ARCH


def test_step_weights_are_the_inverse_across_episode_variance_with_mean_one():
    from mgu_policy.training.data import EpisodeData
    from mgu_policy.training.weighting import step_weights

    g = torch.Generator().manual_seed(0)
    action = torch.randn(40, 5, 2, generator=g)
    action[:, :, 1] *= 3.0  # joint 1 varies 3x more across episodes: a ninth of the weight
    action[:20, 2, 0] = 0.5  # task 0 at step 2: no variation, floored
    data = EpisodeData({}, torch.tensor([0] * 20 + [1] * 20), action, torch.ones(40, 5, dtype=torch.bool), [])
    table = step_weights(data, 2, floor=0.01)
    assert table.shape == (2, 5, 2)
    per_entry = table[data.task]
    assert per_entry.mean().item() == pytest.approx(1.0, rel=1e-5)
    ratio = (table[:, [0, 1, 3, 4], 0] / table[:, [0, 1, 3, 4], 1]).median().item()
    assert ratio == pytest.approx(9.0, rel=0.5)
    assert table[0, 2, 0].item() == pytest.approx(table.max().item())  # the floor: the largest weight
    weighted = data.with_weights(table)
    assert torch.equal(weighted.weights, per_entry)


def test_weights_enter_the_action_terms():
    from mgu_policy.mgu.losses import policy_loss

    pred, target = torch.zeros(1, 6, 2), torch.ones(1, 6, 2)
    mask = torch.ones(1, 6, dtype=torch.bool)
    weights = torch.ones(1, 6, 2)
    weights[0, :, 1] = 3.0
    _, plain = policy_loss(pred, pred, target, mask, None, lambda1=1, lambda2=1, lambda3=0, future_offset=2)
    _, weighted = policy_loss(pred, pred, target, mask, None, lambda1=1, lambda2=1, lambda3=0, future_offset=2,
                              weights=weights)
    assert plain["action"].item() == 1.0 and weighted["action"].item() == pytest.approx(2.0)
    assert weighted["future"].item() == pytest.approx(2.0)


def test_keyframe_weights_single_out_the_steps_a_continued_motion_misses():
    from mgu_policy.training.data import EpisodeData
    from mgu_policy.training.weighting import keyframe_weights

    t = torch.arange(10, dtype=torch.float32)
    action = torch.stack([0.1 * t, torch.zeros(10)], dim=1).unsqueeze(0).repeat(2, 1, 1)  # straight lines
    action[0, 6:, 1] = 1.0  # episode 0: a jump at step 6 (a phase change)
    mask = torch.ones(2, 10, dtype=torch.bool)
    mask[1, 8:] = False  # episode 1 ends at step 8
    data = EpisodeData({}, torch.tensor([0, 0]), action, mask, [])
    w = keyframe_weights(data, floor=0.01)
    assert w.shape == (2, 10, 2) and torch.equal(w[..., 0], w[..., 1])
    assert w[0, 6, 0] == w.max() and w[0, 7, 0] > w[0, 5, 0]  # the jump, and the step after it
    assert w[mask].mean().item() == pytest.approx(1.0, rel=1e-5)
    assert (w[1, 8:] == 0).all()  # padding
    assert w[1, 3, 0] == pytest.approx(w[0, 3, 0].item())  # both floored where the motion continues


def test_a_run_with_keyframe_weighting_trains_and_its_validation_rmse_stays_unweighted(tiny_dataset, tmp_path):
    plain = train(tiny_dataset, "proposed", tmp_path / "a", epochs=1, overrides=dict(SMALL_ARCH), progress=False)
    keyed = train(tiny_dataset, "proposed", tmp_path / "b", epochs=1, progress=False,
                  overrides={**SMALL_ARCH, "step_weighting": "keyframe"})
    assert keyed["config"]["step_weighting"] == "keyframe" and plain["status"] == keyed["status"]
    a, b = (json.loads((tmp_path / x / "metrics.jsonl").read_text().splitlines()[0]) for x in ("a", "b"))
    assert a["train_action"] != b["train_action"]  # the weights enter the loss
    assert "val_rmse_waist" in b  # the per-joint RMSE is of the plain errors
