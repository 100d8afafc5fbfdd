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


def test_protocol_1_layouts_are_the_stored_values():
    """The layout of the first evaluation seed as protocol 1 drew it before protocol 2 existed."""
    lay = draw_layout(1, np.random.default_rng(1_000_000))
    assert lay.pot == (0.29553388473201525, -0.014573437024909236)
    assert lay.pan == (0.28215084084990394, 0.21938206944420874) and lay.pan_yaw == 0.6383498381949191
    assert lay.plate == (0.32084305835405574, -0.23237492411438238)
    assert lay.ball == (0.44463219105961593, 0.10378237551597905)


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


def test_over_ten_thousand_seeds_nothing_overlaps_and_every_grasp_point_is_reachable():
    from kitchen_sim.kinematics import inverse_pointing_down

    grip_back, heights = 0.101, {"ball": 0.02, "handle": 0.022, "lid_a": 0.096, "lid_b": 0.036}  # from the scene
    for seed in range(10_000):
        lay = P2.sample_layout_protocol2(np.random.default_rng(seed))
        pos = {"pot": lay.pot, "pan": lay.pan, "plate": lay.plate}
        assert all(math.dist(pos[a], pos[b]) >= P2.RADIUS[a] + P2.RADIUS[b] + P2.PROP_CLEARANCE - 1e-12
                   for i, a in enumerate(P2.PROPS) for b in P2.PROPS[i + 1:]), seed
        handle = (lay.pan[0] - grip_back * math.cos(lay.pan_yaw), lay.pan[1] - grip_back * math.sin(lay.pan_yaw))
        knob_a = (lay.pot[0] + lay.lid_a_offset[0], lay.pot[1] + lay.lid_a_offset[1])
        knob_b = (lay.plate[0] + lay.lid_b_offset[0], lay.plate[1] + lay.lid_b_offset[1])
        for xy, z in ((lay.ball, heights["ball"]), (handle, heights["handle"]), (knob_a, heights["lid_a"]),
                      (knob_b, heights["lid_b"]), (lay.lid_opening_goal, heights["lid_b"])):
            inverse_pointing_down(np.array([xy[0], xy[1], z]))  # raises UnreachableError if out of reach


def test_the_mean_replay_fails_protocol_2_where_it_passes_protocol_1(tmp_path):
    """A small-sample check of the floor: the mean of 6 demonstrations replayed on 4 tuning seeds."""
    from kitchen_sim import seeds
    from research.protocol2_design import expert_episode, replay

    for protocol, most in ((2, 0), (1, None)):
        env = KitchenEnv("pan_transport", protocol=protocol)
        demos = [a for ok, a in (expert_episode(env, s) for s in seeds.DEMO.seeds("pan_transport", 6)) if ok]
        plan = np.mean(demos, axis=0)
        passed = sum(replay(env, s, plan) for s in seeds.TUNING.seeds("pan_transport", 4))
        if most is not None:
            assert passed <= most, passed
        else:
            assert passed >= 1, passed  # the same replay passes protocol 1's episodes
        env.close()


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
    from benchmarks.cli.main import main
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
    assert "(protocol 2 episodes, not protocol 1)" in capsys.readouterr().err  # both named


def test_a_protocol_1_policy_under_protocol_2_names_both(tmp_path, capsys):
    from benchmarks.cli.main import main

    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({"status": "completed"}))  # no protocol: protocol 1
    code = main(["eval", "--run", str(run), "--protocol", "2", "--rollouts", "1", "--workers", "1",
                 "--cache", str(tmp_path / "c"), "--out", str(tmp_path / "e.json")])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert code == 2 and "trained on protocol 1's episodes" in err and "under protocol 2" in err


def test_a_policy_trained_under_protocol_2_is_scored_under_protocol_2_only(tmp_path, capsys):
    from benchmarks.cli.main import main

    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({"protocol": 2}))
    code = main(["eval", "--run", str(run), "--rollouts", "1", "--workers", "1", "--cache", str(tmp_path / "c"),
                 "--out", str(tmp_path / "e.json")])
    err = capsys.readouterr().err
    assert code == 2 and "trained on protocol 2's episodes" in err and "give --protocol 2" in err


def test_expert_results_under_protocol_2_carry_it_and_are_cached_apart(tmp_path, capsys):
    from benchmarks.cli.main import main

    argv = ["eval", "--expert", "--tasks", "lid_opening", "--rollouts", "1", "--workers", "1",
            "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "e.json")]
    assert main([*argv, "--protocol", "2"]) == 0
    result = json.loads((tmp_path / "e.json").read_text())
    assert result["protocol_version"] == "2.0" and result["rollouts"][0]["protocol"] == 2
    assert list((tmp_path / "cache").glob("*/protocol2/none/lid_opening/*.json"))
    assert main(argv) == 0
    assert json.loads((tmp_path / "e.json").read_text())["protocol_version"] == "1.0"


def test_mgu_table_scores_a_protocol_2_dataset_under_protocol_2_only(tmp_path, capsys):
    from benchmarks.cli.main import main

    out = tmp_path / "p2"
    assert main(["demos", "--out", str(out), "--per-task", "2", "--val-per-task", "1", "--workers", "1",
                 "--protocol", "2"]) == 0
    capsys.readouterr()
    table = ["table", "--data", str(out), "--out", str(tmp_path / "t"), "--runs", str(tmp_path / "runs"),
             "--variants", "mgu_only", "--epochs", "1", "--rollouts", "1", "--selection-rollouts", "0",
             "--workers", "1", "--cache", str(tmp_path / "cache")]
    assert main(table) == 2
    err = capsys.readouterr().err
    assert "holds protocol 2 episodes, and this table scores protocol 1: give --protocol 2" in err
    assert not (tmp_path / "runs").exists()  # refused before anything trained
    assert main([*table, "--protocol", "2"]) == 0
    record = json.loads((tmp_path / "t.json").read_text())
    assert record["protocol_version"] == "2.0" and set(record["rows"]) == {"mgu_only", "blind", "expert"}
    cell = json.loads((tmp_path / "t_cells" / "mgu_only_seed0" / "cell.json").read_text())
    assert cell["key"]["protocol_version"] == "2.0"
    assert list((tmp_path / "cache").glob("*/protocol2/none/lid_opening/*.json"))
    assert not list((tmp_path / "cache").glob("*/none/lid_opening/*.json"))  # nothing under protocol 1's layouts


def test_an_export_records_its_protocol_and_is_refused_under_the_other(tmp_path):
    import numpy as np
    import pytest

    from benchmarks.cli.main import main
    from benchmarks.protocol.labels import check_agent_protocol
    from mgu_policy import checkpoint
    from mgu_policy.variants import build_policy, make_config
    from tests.mgu_policy.export_helpers import SMALL_MGU, STATS_MEAN, STATS_STD

    policy = build_policy(make_config("proposed", **SMALL_MGU))
    policy.set_action_stats(STATS_MEAN, STATS_STD.astype(np.float32))
    for protocol in (1, 2):
        run = tmp_path / f"run{protocol}"
        checkpoint.save(policy, run / "best")
        (run / "summary.json").write_text(json.dumps({"protocol": protocol} if protocol == 2 else {}))
        assert main(["export", "--run", str(run), "--out", str(tmp_path / f"export{protocol}")]) == 0
    deploy = [json.loads((tmp_path / f"export{p}" / "deploy.json").read_text()) for p in (1, 2)]
    assert "protocol" not in deploy[0] and deploy[1]["protocol"] == 2  # protocol 1's exports as they were
    check_agent_protocol(f"export:{tmp_path / 'export2'}", 2)
    with pytest.raises(ValueError, match="trained on protocol 2's episodes and cannot be scored under protocol 1"):
        check_agent_protocol(f"export:{tmp_path / 'export2'}", 1)
