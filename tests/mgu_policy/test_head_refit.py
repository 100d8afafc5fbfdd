"""Refitting the current-step head by ridge (issue #34): the closed form, the choice on the
validation split, and a refitted policy that saves, loads and acts as refitted."""

from __future__ import annotations

import pytest
import torch

from mgu_policy import checkpoint
from mgu_policy.training.data import EpisodeData, action_stats, load_split
from mgu_policy.training.head_refit import head_features, refit_head, ridge
from mgu_policy.variants import build_policy, make_config


def test_ridge_with_no_strength_is_least_squares_with_an_intercept():
    g = torch.Generator().manual_seed(0)
    x = torch.randn(200, 6, generator=g, dtype=torch.float64)
    w_true, b_true = torch.randn(3, 6, generator=g, dtype=torch.float64), torch.tensor([1.0, -2.0, 0.5], dtype=torch.float64)
    y = x @ w_true.T + b_true
    w, b = ridge(x, y, 0.0)
    assert torch.allclose(w, w_true, atol=1e-8) and torch.allclose(b, b_true, atol=1e-8)
    w_strong, _ = ridge(x, y, 100.0)
    assert w_strong.norm() < 0.1 * w.norm()  # the strength shrinks the weights


@pytest.fixture()
def splits(tiny_dataset, tiny_meta):
    train, val = load_split(tiny_dataset, "train"), load_split(tiny_dataset, "val")
    mean, std = action_stats(train)
    return train.normalised(mean, std), val.normalised(mean, std), mean, std


def _policy(tiny_meta, mean, std):
    torch.manual_seed(0)
    policy = build_policy(make_config("proposed", **tiny_meta.config_fields()))
    policy.set_action_stats(mean, std)
    return policy.eval()


def test_refit_never_worsens_validation_and_lowers_training_error(tiny_meta, splits):
    train, val, mean, std = splits
    policy = _policy(tiny_meta, mean, std)
    report = refit_head(policy, train, val)
    assert report["val_mse"][report["chosen"]] == min(report["val_mse"].values())
    assert report["val_mse"][report["chosen"]] <= report["val_mse"]["trained"]
    # an untrained head is far from the least-squares fit on the training steps
    assert min(v for k, v in report["train_mse"].items() if k != "trained") < 0.9 * report["train_mse"]["trained"]
    assert report["steps"]["train"] == int(train.mask.sum())
    # the layer now holds the chosen fit: recomputing the features reproduces its error
    f, y = head_features(policy, val)
    last = policy.head_now[2]
    err = float((f @ last.weight.double().T + last.bias.double() - y).square().mean())
    assert err == pytest.approx(report["val_mse"][report["chosen"]], rel=1e-4)


def test_a_refitted_policy_saves_and_acts_as_refitted(tiny_meta, splits, tmp_path):
    train, val, mean, std = splits
    policy = _policy(tiny_meta, mean, std)
    report = refit_head(policy, train, val, alphas=(1e-3,))
    assert report["chosen"] in ("trained", "0.001")
    checkpoint.save(policy, tmp_path / "best")
    again = checkpoint.load(tmp_path / "best")
    frames = {cam: val.images[cam][0, 0].numpy() for cam in tiny_meta.camera_names}
    policy.reset(), again.reset()
    assert (policy.act(frames, 0) == again.act(frames, 0)).all()


def test_refit_refuses_an_empty_split(tiny_meta, splits):
    train, val, mean, std = splits
    empty = EpisodeData(
        {c: x[:0] for c, x in val.images.items()}, val.task[:0], val.action[:0], val.mask[:0], [])
    with pytest.raises(ValueError, match="validation episodes"):
        refit_head(_policy(tiny_meta, mean, std), train, empty)
