"""``action_baseline=task_step_layout``: a per-(task, step) ridge map from the layout to the action,
fed by the policy's own read-out of h_t; the fit, the command, the detached read-out, export
parity and an exact resume."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from mgu_policy import checkpoint
from mgu_policy.mgu.baseline import lookup, task_step_layout_fit
from mgu_policy.training.data import EpisodeData
from mgu_policy.variants import build_policy, make_config
from tests.mgu_policy.export_helpers import SMALL_MGU, STATS_MEAN, STATS_STD, assert_step_clock_export_parity
from tests.mgu_policy.synthetic import SMALL_ARCH, random_batch
from tests.mgu_policy.test_aiming import _layout_of_file, straight_and_resumed

LAYOUT_BASELINE = {"action_baseline": "task_step_layout", "layout_weight": 10.0, "sample_latents": False}


def _episodes(n: int, steps: list[int], task: int, width: int, g: torch.Generator, fn) -> EpisodeData:
    """``n`` episodes of one task, episode i ``steps[i]`` long, actions ``fn(layout, t)``."""
    t_max = max(steps)
    layout = torch.randn(n, t_max, width, generator=g)
    mask = torch.zeros(n, t_max, dtype=torch.bool)
    for i, length in enumerate(steps):
        mask[i, :length] = True
    action = torch.stack([torch.stack([fn(layout[i, t], t) for t in range(t_max)]) for i in range(n)])
    action = action * mask.unsqueeze(-1)
    return EpisodeData({}, torch.full((n,), task), action, mask, [f"{i}.h5" for i in range(n)],
                       layout * mask.unsqueeze(-1))


def test_the_fit_recovers_a_linear_map_per_step_and_falls_back_to_the_mean():
    g = torch.Generator().manual_seed(0)
    w = torch.randn(4, 3, 2, generator=g)
    b = torch.randn(4, 2, generator=g)
    data = _episodes(12, [4] * 11 + [2], task=1, width=3, g=g, fn=lambda x, t: b[t] + x @ w[t])
    intercept, gain = task_step_layout_fit(data, num_tasks=3, alpha=1e-8)
    assert intercept.shape == (3, 4, 2) and gain.shape == (3, 4, 3, 2)
    torch.testing.assert_close(gain[1], w, atol=1e-4, rtol=1e-4)
    torch.testing.assert_close(intercept[1], b, atol=1e-4, rtol=1e-4)
    assert torch.equal(gain[0], torch.zeros(4, 3, 2)) and torch.equal(intercept[2], torch.zeros(4, 2))
    # one episode real at a step: no gain there, the intercept is its action; past the end: repeated
    single = _episodes(3, [3, 1, 1], task=0, width=3, g=g, fn=lambda x, t: b[t] + x @ w[t])
    intercept, gain = task_step_layout_fit(single, num_tasks=1, alpha=1e-8)
    assert torch.equal(gain[0, 1], torch.zeros(3, 2)) and torch.equal(gain[0, 2], gain[0, 1])
    torch.testing.assert_close(intercept[0, 1], single.action[0, 1])
    # the ridge shrinks the gain
    _, shrunk = task_step_layout_fit(data, num_tasks=3, alpha=100.0)
    assert shrunk[1].norm() < 0.8 * w.norm()
    with pytest.raises(ValueError, match="layout targets"):
        task_step_layout_fit(EpisodeData({}, data.task, data.action, data.mask, data.files), num_tasks=3)


def test_the_command_is_the_map_of_the_read_out_and_the_action_loss_does_not_train_the_read_out():
    torch.manual_seed(0)
    config = make_config("proposed", **SMALL_MGU, **LAYOUT_BASELINE)
    policy = build_policy(config).eval()
    intercept = torch.randn(config.num_tasks, 5, config.action_dim)
    gain = torch.randn(config.num_tasks, 5, config.layout_dim, config.action_dim)
    policy.set_action_baseline(intercept, gain)
    policy.set_action_stats(STATS_MEAN, STATS_STD)
    policy.head_now[2].weight.data.zero_()
    policy.head_now[2].bias.data.zero_()
    hidden, task = torch.randn(2, config.gru_hidden), torch.tensor([1, 4])
    for step in (0, 3, 9):  # 9: past the table's end, its last row
        time = torch.tensor([step, step])
        expected = lookup(intercept, task, time) + (
            policy.baseline_readout(hidden).unsqueeze(1) @ lookup(gain, task, time)).squeeze(1)
        torch.testing.assert_close(policy.command(hidden, task, time),
                                   expected * torch.as_tensor(STATS_STD) + torch.as_tensor(STATS_MEAN))
    policy = build_policy(make_config("proposed", **LAYOUT_BASELINE)).train()  # at the benchmark's image sizes
    policy.set_action_baseline(torch.randn(5, 6, 5), torch.randn(5, 6, 14, 5))
    objective = policy.objective(random_batch())
    objective.parts["action"].backward(retain_graph=True)
    assert policy.baseline_readout.weight.grad is None or not policy.baseline_readout.weight.grad.any()
    objective.parts["layout_baseline"].backward()
    assert policy.baseline_readout.weight.grad.abs().sum() > 0  # trained by the layout term alone
    with pytest.raises(ValueError, match="layout gain"):
        policy.set_action_baseline(intercept)
    with pytest.raises(ValueError, match="gain must have shape"):
        policy.set_action_baseline(intercept, gain[:, :2])
    with pytest.raises(ValueError, match="needs h_t"):
        policy.baseline(task, torch.tensor([0, 0]))
    with pytest.raises(ValueError, match="set layout_weight > 0"):
        make_config("proposed", action_baseline="task_step_layout")


def test_a_policy_with_a_layout_baseline_exports_with_parity(tmp_path):
    torch.manual_seed(0)
    config = make_config("proposed", **SMALL_MGU, **LAYOUT_BASELINE)
    policy = build_policy(config)
    policy.set_action_stats(STATS_MEAN, STATS_STD)
    policy.set_action_baseline(0.3 * torch.randn(config.num_tasks, 12, config.action_dim),
                               0.1 * torch.randn(config.num_tasks, 12, config.layout_dim, config.action_dim))
    assert_step_clock_export_parity(policy, tmp_path)  # the rollout's 60 steps run past the 12-step table


def test_training_with_a_layout_baseline_stores_the_map_and_resumes_bit_identical(tiny_dataset, tmp_path, monkeypatch):
    overrides = {**SMALL_ARCH, **LAYOUT_BASELINE, "layout_dim": 7}
    straight, resumed = straight_and_resumed(tiny_dataset, tmp_path, monkeypatch, overrides, _layout_of_file)
    assert straight.keys() == resumed.keys() and {"baseline_table", "baseline_gain"} <= set(straight)
    assert all(torch.equal(straight[k], resumed[k]) for k in straight)
    assert straight["baseline_gain"].abs().sum() > 0 and straight["baseline_gain"].shape[1] > 1
    lines = [json.loads(x) for x in (tmp_path / "straight/metrics.jsonl").read_text().splitlines()]
    assert "train_layout_baseline" in lines[0]
    policy = checkpoint.load(tmp_path / "straight/last")  # the map's length comes from the checkpoint
    assert torch.equal(policy.baseline_gain, straight["baseline_gain"])
    assert np.isfinite(policy.baseline_gain.numpy()).all()

