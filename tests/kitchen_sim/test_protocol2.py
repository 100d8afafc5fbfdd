"""Protocol 2's layouts (the props trade places, the ball anywhere free, lid_opening's goal fitted to
the layout) and protocol 1 kept exactly as it was; the protocol recorded in datasets and results and
refused across protocols."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import layout_protocol2 as P2
from kitchen_sim.env import KitchenEnv
from kitchen_sim.layout import NOMINAL, sample_layout
from kitchen_sim.protocols import check_protocol, draw_layout

DRAWS = [P2.sample_layout_protocol2(np.random.default_rng(seed)) for seed in range(400)]


def test_protocol_1_draws_exactly_the_layouts_it_always_drew():
    for seed in range(20):
        assert draw_layout(1, np.random.default_rng(seed)) == sample_layout(np.random.default_rng(seed))
    env = KitchenEnv("lid_opening")
    env.reset(seed=1_000_000)
    assert env.protocol == 1 and env.layout == sample_layout(np.random.default_rng(1_000_000))
    assert env.layout.lid_goal_offset == (0.12, -0.07)


def test_the_props_trade_places_among_the_three_spots():
    def order(layout):
        return tuple(min(range(3), key=lambda i: math.dist(getattr(layout, n), P2.SLOTS[i])) for n in P2.PROPS)

    orders = {order(lay) for lay in DRAWS}
    assert len(orders) == 6  # every assignment of pot, pan and plate to the spots occurs


def test_no_two_things_overlap_and_everything_is_within_reach():
    for lay in DRAWS:
        pos = {"pot": lay.pot, "pan": lay.pan, "plate": lay.plate}
        for i, a in enumerate(P2.PROPS):
            for b in P2.PROPS[i + 1:]:
                assert math.dist(pos[a], pos[b]) >= P2.RADIUS[a] + P2.RADIUS[b] + P2.PROP_CLEARANCE - 1e-12
        assert P2.BALL_REACH[0] - 1e-9 <= math.hypot(*lay.ball) <= P2.BALL_REACH[1] + 1e-9
        assert lay.lid_goal_offset in P2.LID_GOAL_OFFSETS
        assert math.hypot(*lay.lid_opening_goal) <= P2.LID_GOAL_REACH + 1e-12
        assert not P2._in_sink(lay.ball)
        assert P2._handle_distance(lay.ball, lay.pan, lay.pan_yaw) >= 0.02 + P2.HANDLE_HALF_WIDTH + P2.BALL_CLEARANCE - 1e-12


def test_the_handle_distance_measures_from_the_handle_toward_the_robot():
    pan, yaw = (0.30, 0.0), 0.0  # the handle runs from x = 0.235 to 0.145 along y = 0
    assert P2._handle_distance((0.20, 0.0), pan, yaw) == pytest.approx(0.0)
    assert P2._handle_distance((0.20, 0.05), pan, yaw) == pytest.approx(0.05)
    assert P2._handle_distance((0.40, 0.0), pan, yaw) > 0.1  # beyond the pan, away from the handle


def test_the_ball_and_the_goal_spot_move_far_more_than_under_protocol_1():
    spread = np.std([lay.ball for lay in DRAWS], axis=0)
    p1 = np.std([sample_layout(np.random.default_rng(s)).ball for s in range(400)], axis=0)
    assert (spread > 4 * p1).all()
    assert len({lay.lid_goal_offset for lay in DRAWS}) >= 2
    assert max(math.dist(lay.pot, NOMINAL["pot"]) for lay in DRAWS) > 0.15


def test_an_env_under_protocol_2_draws_protocol_2_layouts_per_seed():
    env = KitchenEnv("ball_transport", protocol=2)
    env.reset(seed=5)
    first = env.layout
    env.reset(seed=5)
    assert env.layout == first  # a pure function of the seed
    assert first == P2.sample_layout_protocol2(np.random.default_rng(5))


@pytest.mark.parametrize("bad", [0, 3, "2", None, True, 1.5])
def test_an_unknown_protocol_is_refused_naming_the_valid_ones(bad):
    with pytest.raises(ValueError, match="valid: 1, 2"):
        check_protocol(bad)
    with pytest.raises(ValueError, match="valid: 1, 2"):
        KitchenEnv("lid_opening", protocol=bad)


def test_layout_spread_is_protocol_1s_option_only():
    with pytest.raises(ValueError, match="protocol 1's layouts only"):
        draw_layout(2, np.random.default_rng(0), 1.5)


def test_demos_record_their_protocol_and_a_rerun_under_the_other_is_refused(tmp_path, capsys):
    from benchmarks.cli import main
    from kitchen_sim.validation import validate

    out = tmp_path / "p2"
    argv = ["demos", "--out", str(out), "--per-task", "2", "--val-per-task", "1", "--tasks", "lid_opening",
            "--workers", "1"]
    assert main([*argv, "--protocol", "2"]) == 0
    assert json.loads((out / "manifest.json").read_text())["protocol"] == 2 and validate(out) == {}
    import h5py

    with h5py.File(next(out.rglob("*.hdf5")), "r") as f:
        assert int(f.attrs["protocol"]) == 2
    capsys.readouterr()
    assert main(argv) == 2
    assert "protocol 2" in capsys.readouterr().err


def test_a_policy_trained_under_protocol_2_is_scored_under_protocol_2_only(tmp_path, capsys):
    from benchmarks.cli import main

    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({"protocol": 2}))
    code = main(["eval", "--run", str(run), "--rollouts", "1", "--workers", "1", "--cache", str(tmp_path / "c"),
                 "--out", str(tmp_path / "e.json")])
    err = capsys.readouterr().err
    assert code == 2 and "trained on protocol 2's episodes" in err and "give --protocol 2" in err


def test_expert_results_under_protocol_2_carry_it_and_are_cached_apart(tmp_path, capsys):
    from benchmarks.cli import main

    argv = ["eval", "--expert", "--tasks", "lid_opening", "--rollouts", "1", "--workers", "1",
            "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "e.json")]
    assert main([*argv, "--protocol", "2"]) == 0
    result = json.loads((tmp_path / "e.json").read_text())
    assert result["protocol_version"] == "2.0" and result["rollouts"][0]["protocol"] == 2
    assert list((tmp_path / "cache").glob("*/protocol2/none/lid_opening/*.json"))
    assert main(argv) == 0
    assert json.loads((tmp_path / "e.json").read_text())["protocol_version"] == "1.0"


def test_mgu_table_refuses_a_protocol_2_dataset_before_training(tmp_path, capsys):
    from benchmarks.cli import main

    out = tmp_path / "p2"
    assert main(["demos", "--out", str(out), "--per-task", "2", "--val-per-task", "1", "--tasks", "lid_opening",
                 "--workers", "1", "--protocol", "2"]) == 0
    capsys.readouterr()
    assert main(["table", "--data", str(out), "--out", str(tmp_path / "t"), "--runs", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert "scores protocol 1 only for now" in err and "--protocol 2" in err
    assert not (tmp_path / "runs").exists()
