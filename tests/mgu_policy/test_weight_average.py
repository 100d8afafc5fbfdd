"""`ema_decay`: the weight average is the formula's, swapped in and out exactly, saved and resumed."""

from __future__ import annotations

import pytest
import torch
from safetensors.torch import load_file

from mgu_policy.training.weight_average import WeightAverage
from mgu_policy.variants import build_policy, make_config
from tests.mgu_policy.synthetic import SMALL_ARCH
from tests.mgu_policy.test_aiming import straight_and_resumed


def _policy():
    torch.manual_seed(0)
    return build_policy(make_config("proposed", **SMALL_ARCH))


def test_the_average_follows_its_formula_and_is_swapped_in_and_back_exactly():
    policy = _policy()
    name = "encoders.top.conv.0.weight"
    start = policy.state_dict()[name].clone()
    average = WeightAverage(policy, decay=0.9)
    expected = start.clone()
    for n in range(1, 4):
        with torch.no_grad():
            for p in policy.parameters():
                p.add_(0.1)
        average.update(policy)
        d = min(0.9, (1 + n) / (10 + n))
        expected = d * expected + (1 - d) * policy.state_dict()[name]
    live = {k: v.clone() for k, v in policy.state_dict().items()}
    assert torch.allclose(average.average[name], expected, atol=1e-6)
    assert not torch.allclose(average.average[name], live[name])
    with average.applied(policy):
        assert torch.equal(policy.state_dict()[name], average.average[name])
    assert all(torch.equal(v, live[k]) for k, v in policy.state_dict().items())  # the live weights back, bit for bit


def test_frozen_parameters_average_to_their_live_values():
    policy = _policy()
    average = WeightAverage(policy, decay=0.99)
    first = next(p for p in policy.parameters())
    with torch.no_grad():
        first.add_(1.0)
    average.update(policy)
    first.requires_grad_(False)
    average.adopt_frozen(policy)
    name = next(n for n, p in policy.named_parameters() if p is first)
    assert torch.equal(average.average[name], first.detach())


@pytest.mark.parametrize("bad", [1.0, -0.1])
def test_a_decay_outside_zero_to_one_is_refused(bad):
    with pytest.raises(ValueError, match="ema_decay must be in"):
        make_config("proposed", ema_decay=bad)


def test_a_run_with_a_weight_average_saves_it_and_resumes_bit_identical(tiny_dataset, tmp_path, monkeypatch):
    fields = {**SMALL_ARCH, "ema_decay": 0.8, "sample_latents": False, "frozen_encoder_epoch": 2}
    straight, resumed = straight_and_resumed(tiny_dataset, tmp_path, monkeypatch, fields)
    assert straight.keys() == resumed.keys() and all(torch.equal(straight[k], resumed[k]) for k in straight)
    state = torch.load(tmp_path / "straight/training_state/state.pt", weights_only=True)
    live, average = state["model"], state["average"]["average"]
    differs = [k for k in straight if not torch.equal(straight[k], live[k])]
    assert differs and all(torch.equal(straight[k], average[k]) for k in straight)  # `last` holds the average
    best = load_file(tmp_path / "straight/best/model.safetensors")  # keep="best" by validation, also averaged
    assert any(not torch.equal(best[k], live[k]) for k in best)
    frozen = [k for k in straight if k.startswith("encoders.") and ".conv" in k]
    assert all(torch.equal(average[k], live[k]) for k in frozen)  # the frozen image part: its live weights
