"""``action_baseline=task_step_mean``: the heads predict the residual to the task's mean action at
each step; the table, the policy's own step clock, windows, export parity and an exact resume."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from mgu_policy import checkpoint
from mgu_policy.mgu.baseline import lookup, task_step_means
from mgu_policy.training.data import EpisodeData, crop_windows
from mgu_policy.variants import build_policy, make_config
from tests.mgu_policy.export_helpers import SMALL_MGU, STATS_MEAN, STATS_STD, assert_step_clock_export_parity, random_images
from tests.mgu_policy.synthetic import SMALL_ARCH, random_batch
from tests.mgu_policy.test_aiming import straight_and_resumed

BASELINE = {"action_baseline": "task_step_mean", "sample_latents": False}


def _episodes(actions: list[np.ndarray], tasks: list[int]) -> EpisodeData:
    steps = max(len(a) for a in actions)
    action = torch.zeros(len(actions), steps, actions[0].shape[1])
    mask = torch.zeros(len(actions), steps, dtype=torch.bool)
    for i, a in enumerate(actions):
        action[i, :len(a)] = torch.from_numpy(a)
        mask[i, :len(a)] = True
    return EpisodeData({}, torch.tensor(tasks), action, mask, [f"{i}.h5" for i in range(len(actions))])


def test_the_table_is_the_mean_over_the_episodes_real_at_each_step_and_repeats_the_last():
    a = np.arange(8, dtype=np.float32).reshape(4, 2)  # task 0, 4 steps
    b = np.full((2, 2), 10.0, np.float32)  # task 0, 2 steps
    c = np.full((3, 2), -1.0, np.float32)  # task 2, 3 steps
    table = task_step_means(_episodes([a, b, c], [0, 0, 2]), num_tasks=3)
    assert table.shape == (3, 4, 2)
    assert torch.equal(table[0, :2], torch.from_numpy((a[:2] + b) / 2))
    assert torch.equal(table[0, 2:], torch.from_numpy(a[2:]))  # b has ended: a alone
    assert torch.equal(table[1], torch.zeros(4, 2))  # no episode of task 1
    assert torch.equal(table[2], torch.full((4, 2), -1.0))  # step 3 repeats step 2
    assert torch.equal(lookup(table, torch.tensor([0, 2]), torch.tensor([9, 1])), torch.stack([table[0, 3], table[2, 1]]))


def test_an_untrained_residual_replays_the_table_and_the_clock_restarts_at_reset():
    torch.manual_seed(0)
    config = make_config("proposed", **SMALL_MGU, **BASELINE)
    policy = build_policy(config).eval()
    table = torch.randn(config.num_tasks, 5, config.action_dim)
    policy.set_action_baseline(table)
    policy.set_action_stats(STATS_MEAN, STATS_STD)
    for layer in (policy.head_now[2],):  # a head that outputs nothing: the command is the table
        layer.weight.data.zero_()
        layer.bias.data.zero_()
    images = random_images(config.image_shapes, np.random.default_rng(0))
    for _episode in range(2):
        policy.reset()
        for t in range(7):
            expected = table[3, min(t, 4)].numpy() * STATS_STD + STATS_MEAN
            np.testing.assert_allclose(policy.act(images, 3), expected, rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="shape"):
        policy.set_action_baseline(torch.zeros(2, 2, 2))
    with pytest.raises(ValueError, match="shape"):
        policy.set_action_baseline(torch.zeros(config.num_tasks, 0, config.action_dim))
    with pytest.raises(ValueError, match="no action baseline"):
        build_policy(make_config("proposed")).set_action_baseline(table)
    with pytest.raises(ValueError, match="action_baseline must be one of"):
        make_config("proposed", action_baseline="per_task")


def test_the_baseline_enters_the_loss_at_each_steps_own_index_in_windows():
    """A window's steps look their baseline up at their index in the episode: with a warm-up that
    reaches the start, the window's loss equals the whole episode's on the same steps."""
    torch.manual_seed(0)
    config = make_config("proposed", **BASELINE, future_offset=1)
    policy = build_policy(config).eval()
    policy.set_action_baseline(torch.randn(config.num_tasks, 10, config.action_dim))
    batch = random_batch(t=10, layout=False)
    cut = crop_windows(batch, 4, 100, torch.Generator().manual_seed(2))
    starts = [int(m.nonzero()[0]) for m in cut["mask"]]
    assert any(s > 0 for s in starts)
    full_mask = torch.zeros_like(batch["mask"])
    for i, s in enumerate(starts):
        full_mask[i, s:s + 4] = True
        assert torch.equal(cut["time"][i, s:s + 4], torch.arange(s, s + 4))
    reference = policy.objective({**batch, "mask": full_mask}).metrics["action"]
    assert policy.objective(cut).metrics["action"] == pytest.approx(reference, rel=1e-5)
    shifted = policy.objective({**cut, "time": cut["time"] + 1}).metrics["action"]
    assert shifted != pytest.approx(reference, rel=1e-3)  # the index matters


def test_a_policy_with_a_baseline_exports_with_parity_past_the_tables_end(tmp_path):
    torch.manual_seed(0)
    config = make_config("proposed", **SMALL_MGU, **BASELINE)
    policy = build_policy(config)
    policy.set_action_stats(STATS_MEAN, STATS_STD)
    policy.set_action_baseline(0.3 * torch.randn(config.num_tasks, 12, config.action_dim))
    assert_step_clock_export_parity(policy, tmp_path)  # the rollout's 60 steps run past the 12-step table


def test_training_with_a_baseline_stores_the_table_and_resumes_bit_identical(tiny_dataset, tmp_path, monkeypatch):
    overrides = {**SMALL_ARCH, **BASELINE, "train_window": 6, "window_warmup": 2}
    straight, resumed = straight_and_resumed(tiny_dataset, tmp_path, monkeypatch, overrides)
    assert straight.keys() == resumed.keys() and "baseline_table" in straight
    assert all(torch.equal(straight[k], resumed[k]) for k in straight)
    assert straight["baseline_table"].abs().sum() > 0  # filled from the training episodes
    config = json.loads((tmp_path / "straight/config.json").read_text())
    assert config["action_baseline"] == "task_step_mean" and straight["baseline_table"].shape[1] > 1
    policy = checkpoint.load(tmp_path / "straight/last")  # the table's length comes from the checkpoint
    assert torch.equal(policy.baseline_table, straight["baseline_table"])
