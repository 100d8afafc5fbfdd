"""The perception diagnostic: its leave-one-out read-out against a brute-force refit, its floor on
noise, and one small run on an untrained policy."""

import json

import numpy as np
import pytest
import torch

from mgu_policy import checkpoint
from mgu_policy.variants import build_policy, make_config
from research import perception


def brute_force_rmse_cm(x, y, alpha):
    x, y = np.asarray(x, float), np.asarray(y, float)
    errors = []
    for i in range(len(y)):
        keep = np.arange(len(y)) != i
        xm, ym = x[keep].mean(axis=0), y[keep].mean(axis=0)
        scale = (x - x.mean(axis=0)).std(axis=0)  # the scale of every row, as the closed form uses
        a = (x[keep] - xm) / scale
        coef = np.linalg.solve(a.T @ a + alpha * np.eye(x.shape[1]), a.T @ (y[keep] - ym))
        errors.append(y[i] - (ym + ((x[i] - xm) / scale) @ coef))
    return float(np.sqrt(np.mean(np.square(errors)))) * 100


def test_closed_form_is_the_leave_one_out_refit():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(25, 4))
    y = 0.01 * x[:, :2] + 0.002 * rng.normal(size=(25, 2))
    assert perception.loo_rmse_cm(x, y, alphas=(2.0,)) == pytest.approx(brute_force_rmse_cm(x, y, 2.0), rel=1e-6)


def test_knowing_nothing_is_the_spread_and_a_perfect_stage_is_near_zero():
    rng = np.random.default_rng(1)
    y = rng.uniform(-0.025, 0.025, size=(200, 2))
    none = perception.loo_rmse_cm(np.zeros((200, 0)), y)
    assert none == pytest.approx(2.5 / np.sqrt(3), rel=0.1)  # a uniform +-2.5 cm
    assert perception.loo_rmse_cm(y * 3 + 1, y) < 0.01
    assert perception.loo_rmse_cm(rng.normal(size=(200, 3)), y) >= none * 0.97  # noise reads nothing
    with pytest.raises(ValueError, match="at least 3"):
        perception.loo_rmse_cm(np.zeros((2, 1)), y[:2])


def test_a_small_run_writes_every_stage_for_both_moments(tmp_path):
    torch.manual_seed(0)
    policy = build_policy(make_config("proposed", encoder="keypoints", num_keypoints=4))
    checkpoint.save(policy, tmp_path / "run" / "best")
    code = perception.main([str(tmp_path / "run"), "--tasks", "ball_transport", "lid_closing",
                            "--seeds", "3", "--out", str(tmp_path / "p")])
    assert code == 0
    result = json.loads((tmp_path / "p.json").read_text())["cm"]
    assert set(result) == {"start", "approach"}  # the place moment only when asked
    stages = set(result["start"])
    assert {"none", "top features", "top mean", "top sample", "fused", "hidden", "command"} <= stages
    assert all(v["median"] >= 0 for v in result["approach"].values())
    assert "| hidden |" in (tmp_path / "p.md").read_text()


def test_the_episodes_are_drawn_under_the_runs_protocol(tmp_path):
    torch.manual_seed(0)
    policy = build_policy(make_config("proposed"))
    balls = {p: [r["object"] for r in perception.collect(policy, ["ball_transport"], 3, protocol=p)] for p in (1, 2)}
    assert not np.allclose(balls[1], balls[2])
    checkpoint.save(policy, tmp_path / "run" / "best")
    (tmp_path / "run" / "summary.json").write_text(json.dumps({"protocol": 2}))
    assert perception.main([str(tmp_path / "run"), "--tasks", "lid_closing", "--seeds", "3",
                            "--out", str(tmp_path / "p")]) == 0
    assert json.loads((tmp_path / "p.json").read_text())["protocol"] == 2


def test_the_place_moment_reads_the_goal_of_the_tasks_whose_goal_moves():
    assert perception.moment_steps(["start", "descend", "close", "lift", "carry", "lower"], place=True) == \
        {"start": 0, "approach": 0, "place": 4}
    assert "place" not in perception.moment_steps(["start", "above", "descend", "close"], place=True)
    torch.manual_seed(0)
    policy = build_policy(make_config("proposed"))
    rows = perception.collect(policy, ["lid_closing", "pan_transport"], 3, place=True)
    closing = [r for r in rows if r["task"] == "lid_closing"]
    assert all("place" in r["stages"] and len(r["goal"]) == 2 for r in closing)
    assert all("place" not in r["stages"] and "goal" not in r for r in rows if r["task"] == "pan_transport")
    pans = np.array([r["goal"] for r in closing])
    assert not np.allclose(pans, pans[0])  # the pan's place changes with the layout
    result = perception.readouts(rows)
    assert set(result["place"]["none"]) == {"lid_closing", "median"}
    assert set(result["start"]["none"]) == {"lid_closing", "pan_transport", "median"}
