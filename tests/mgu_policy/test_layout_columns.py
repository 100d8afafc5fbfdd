"""`layout_columns`: the layout term counts only the target columns listed for each episode's task."""

from __future__ import annotations

import pytest
import torch

from benchmarks.cli.args import named_values
from kitchen_sim.layout_targets import LAYOUT_NAMES, task_own_columns
from mgu_policy.config_base import config_to_dict
from mgu_policy.mgu.config import MGUConfig
from mgu_policy.mgu.layout_terms import column_weights
from mgu_policy.variants import build_policy, make_config
from tests.mgu_policy.synthetic import random_batch

TASKS = ("lid_opening", "pan_transport", "ball_transport", "lid_closing", "lid_transport")


def _layout_metric(policy, batch) -> float:
    with torch.no_grad():
        return policy.objective(batch).metrics["layout"]


@pytest.mark.parametrize("stage", ["hidden", "views", "views_shared"])
def test_the_term_counts_the_listed_columns_only(stage):
    torch.manual_seed(0)
    columns = {"lid_opening": [0, 1], "ball_transport": [10, 11, 4, 5]}  # task 1 (pan_transport) not named
    policy = build_policy(make_config("proposed", layout_weight=1.0, layout_stage=stage, sample_latents=False,
                                      layout_columns=columns)).eval()
    batch = random_batch()  # tasks 0, 1, 2
    before = _layout_metric(policy, batch)
    unlisted = {**batch, "layout": batch["layout"].clone()}
    unlisted["layout"][0, :, 5] += 3.0  # lid_opening's column 5 is not its own
    unlisted["layout"][2, :, 0] += 3.0  # nor ball_transport's column 0
    assert _layout_metric(policy, unlisted) == pytest.approx(before, rel=1e-6)
    for episode, column in ((0, 1), (2, 11), (1, 7)):  # listed ones, and any of the unnamed task's
        listed = {**batch, "layout": batch["layout"].clone()}
        listed["layout"][episode, :, column] += 3.0
        assert _layout_metric(policy, listed) > before + 0.1
    every = build_policy(make_config("proposed", layout_weight=1.0, layout_stage=stage, sample_latents=False)).eval()
    every.load_state_dict(policy.state_dict())
    assert _layout_metric(every, unlisted) > before + 0.1  # without the option every column counts


def test_the_weights_mean_over_the_listed_columns():
    config = make_config("proposed", layout_weight=1.0, layout_columns={"pan_transport": [2, 3]})
    weights = column_weights(config, torch.tensor([1, 0]))
    assert weights[0].tolist() == [0, 0, 1, 1] + [0] * 10 and weights[1].tolist() == [1] * 14
    assert column_weights(make_config("proposed", layout_weight=1.0), torch.tensor([0])) is None


@pytest.mark.parametrize(("columns", "message"), [
    ({"stir_soup": [0]}, "not one of task_names"),
    ({"ball_transport": []}, "at least one"),
    ({"ball_transport": [10, 10]}, "distinct"),
    ({"ball_transport": [14]}, r"columns 0\.\.13"),
])
def test_bad_columns_are_refused_naming_the_problem(columns, message):
    with pytest.raises(ValueError, match=message):
        make_config("proposed", layout_weight=1.0, layout_columns=columns)


def test_task_own_names_each_tasks_object_and_moving_goal_and_survives_the_config_file():
    own = task_own_columns()
    assert set(own) == set(TASKS)
    names = {task: [LAYOUT_NAMES[i] for i in columns] for task, columns in own.items()}
    assert names["ball_transport"] == ["ball_x", "ball_y", "pan_x", "pan_y"]
    assert names["lid_transport"] == ["lid_b_x", "lid_b_y"]  # its goal, the sink, is fixed
    assert "pan_yaw_cos" in names["pan_transport"]
    fields = named_values({"layout_columns": "task_own", "lr": 1e-3})
    assert fields["lr"] == 1e-3 and fields["layout_columns"]["lid_opening"] == list(own["lid_opening"])
    config = make_config("proposed", layout_weight=1.0, **{k: v for k, v in fields.items() if k != "lr"})
    assert MGUConfig(**config_to_dict(config)).layout_columns == config.layout_columns  # JSON lists -> tuples
    with pytest.raises(ValueError, match='"task_own"'):
        named_values({"layout_columns": "own"})
