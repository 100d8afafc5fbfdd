"""The learning-rate schedule: the formula at the first, middle and last step, warm-up, the
scheduler applying it, and its limits."""

import math
from types import SimpleNamespace

import pytest
import torch

from mgu_policy.act.config import ACTConfig
from mgu_policy.mgu.config import MGUConfig
from mgu_policy.training.schedule import lr_at, make_scheduler

TOTAL = 101  # an odd count of steps has a middle one: step 50


def _config(**fields):
    return SimpleNamespace(**{"lr": 2e-3, "lr_schedule": "cosine", "warmup_steps": 0,
                              "lr_final_fraction": 0.01, **fields})


def test_cosine_is_lr_at_the_first_step_the_mean_in_the_middle_and_the_floor_at_the_end():
    c = _config()
    assert lr_at(0, TOTAL, c) == pytest.approx(2e-3, rel=1e-12)
    assert lr_at(50, TOTAL, c) == pytest.approx((2e-3 + 2e-5) / 2, rel=1e-12)
    assert lr_at(TOTAL - 1, TOTAL, c) == pytest.approx(2e-5, rel=1e-12)
    step = 17  # anywhere: lr_end + (lr - lr_end) (1 + cos(pi t / (T - 1))) / 2
    assert lr_at(step, TOTAL, c) == pytest.approx(
        2e-5 + (2e-3 - 2e-5) * (1 + math.cos(math.pi * step / (TOTAL - 1))) / 2, rel=1e-12)


def test_warm_up_rises_linearly_then_the_cosine_starts_at_lr():
    c = _config(warmup_steps=10)
    assert lr_at(0, TOTAL, c) == pytest.approx(2e-4)
    assert lr_at(4, TOTAL, c) == pytest.approx(1e-3)
    assert lr_at(9, TOTAL, c) == pytest.approx(2e-3)
    assert lr_at(10, TOTAL, c) == pytest.approx(2e-3)
    middle = 10 + (TOTAL - 1 - 10) // 2  # 55: progress 1/2 through the 90 cosine steps
    assert lr_at(middle, TOTAL, c) == pytest.approx((2e-3 + 2e-5) / 2)
    assert lr_at(TOTAL - 1, TOTAL, c) == pytest.approx(2e-5)
    assert lr_at(TOTAL + 5, TOTAL, c) == pytest.approx(2e-5)  # past the end: the floor


def test_constant_is_exactly_lr_after_the_warm_up():
    c = _config(lr_schedule="constant")
    assert [lr_at(s, TOTAL, c) for s in (0, 50, TOTAL - 1)] == [2e-3] * 3
    c = _config(lr_schedule="constant", warmup_steps=4)
    assert lr_at(1, TOTAL, c) == pytest.approx(1e-3)
    assert lr_at(TOTAL - 1, TOTAL, c) == 2e-3


@pytest.mark.parametrize("schedule", ["constant", "cosine"])
def test_the_scheduler_gives_the_optimiser_lr_at_every_step(schedule):
    config = MGUConfig(lr_schedule=schedule, warmup_steps=3, lr_final_fraction=0.1)
    param = torch.nn.Parameter(torch.zeros(2))
    optimizer = torch.optim.AdamW([param], lr=config.lr)
    scheduler = make_scheduler(optimizer, 20, config)
    seen = []
    for _ in range(20):
        seen.append(optimizer.param_groups[0]["lr"])
        param.grad = torch.ones(2)
        optimizer.step()
        scheduler.step()
    assert seen == pytest.approx([lr_at(s, 20, config) for s in range(20)], rel=1e-12)
    assert seen[-1] == pytest.approx(config.lr * (0.1 if schedule == "cosine" else 1.0))


def test_a_constant_lr_without_warm_up_is_exactly_the_configured_one():
    config = MGUConfig(lr_schedule="constant", warmup_steps=0)
    param = torch.nn.Parameter(torch.zeros(1))
    optimizer = torch.optim.AdamW([param], lr=config.lr)
    scheduler = make_scheduler(optimizer, 5, config)
    for _ in range(5):
        assert optimizer.param_groups[0]["lr"] == config.lr
        param.grad = torch.ones(1)
        optimizer.step()
        scheduler.step()


def test_the_warm_up_takes_at_most_a_quarter_of_a_short_run():
    c = _config(warmup_steps=50)
    assert lr_at(0, 1200, c) == pytest.approx(2e-3 / 50)  # the recipe's run: the full 50 steps
    assert lr_at(49, 1200, c) == pytest.approx(2e-3)
    assert lr_at(0, 8, c) == pytest.approx(1e-3)  # 8 steps: a warm-up of 2, then the cosine
    assert lr_at(2, 8, c) == pytest.approx(2e-3) and lr_at(7, 8, c) == pytest.approx(2e-5)


@pytest.mark.parametrize("cls", [MGUConfig, ACTConfig])
@pytest.mark.parametrize("field, value, match", [
    ("lr_schedule", "step", "lr_schedule must be one of .* got 'step'"),
    ("warmup_steps", -1, "warmup_steps must be >= 0, got -1"),
    ("lr_final_fraction", 1.5, r"lr_final_fraction must be in \[0, 1\], got 1.5"),
])
def test_both_configs_validate_the_schedule_fields(cls, field, value, match):
    with pytest.raises(ValueError, match=match):
        cls(**{field: value})
    assert (cls().lr_schedule, cls().warmup_steps, cls().epochs) == ("cosine", 50, 150)  # one recipe for every row
