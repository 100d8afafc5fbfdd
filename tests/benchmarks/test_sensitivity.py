"""The object/arm sensitivity probe: its mechanics on a policy whose answer is known, and its input checks."""

import numpy as np
import pytest

from kitchen_sim.env import EnvPool
from kitchen_sim.scene import SceneIndex
from kitchen_sim.seeds import TUNING
from kitchen_sim.visual import ViewRenderer
from research import sensitivity


class ConstantPolicy:
    """Ignores its images: both gains must come out 0."""

    def reset(self):
        pass

    def act(self, images, task):
        assert set(images) == {"top", "side", "hand"}
        return np.array([0.1, 0.0, 0.0, 0.0, 0.0], np.float32)


class HandViewPolicy:
    """Waist = how far right the hand view's dark pixels lie: moving the object or turning the
    arm moves them, so both gains come out nonzero and of opposite signs."""

    def reset(self):
        pass

    def act(self, images, task):
        dark = images["hand"].sum(-1) < 150
        column = np.nonzero(dark)[1].mean() if dark.any() else 32.0
        return np.array([column / 100.0, 0, 0, 0, 0], np.float32)


def test_close_step_is_the_first_closing_command():
    assert sensitivity.close_step(["start", "descend", "close", "close", "lift"]) == 2


@pytest.fixture(scope="module")
def probe_tools():
    views = ViewRenderer()
    with EnvPool() as envs:
        yield views, SceneIndex.build(views.model), envs
    views.close()


def test_a_policy_blind_to_its_images_has_zero_gains(probe_tools):
    views, index, envs = probe_tools
    seed = TUNING.seeds("lid_opening", 1, skip=sensitivity.SEED_SKIP)[0]
    row = sensitivity.probe_episode(ConstantPolicy(), views, index, "lid_opening", seed, envs, delta=0.01)
    assert row["object_gain"] == 0 and row["arm_gain"] == 0 and row["reach_gain"] == 0
    assert 0.15 < row["radius_m"] < 0.5 and row["close_step"] > 0


def test_the_probe_moves_the_object_and_the_arm_in_the_hand_view(probe_tools):
    views, index, envs = probe_tools
    seed = TUNING.seeds("lid_opening", 1, skip=sensitivity.SEED_SKIP)[0]
    row = sensitivity.probe_episode(HandViewPolicy(), views, index, "lid_opening", seed, envs, delta=0.01)
    assert row["object_gain"] != 0 and row["arm_gain"] != 0
    assert np.sign(row["object_gain"]) != np.sign(row["arm_gain"])


def test_summary_takes_medians_per_task_and_over_all():
    rows = [{"task": "a", "object_gain": g, "arm_gain": 1 - g, "reach_gain": r}
            for g, r in ((0.0, 0.1), (0.2, None), (1.0, 0.5))]
    rows.append({"task": "b", "object_gain": 0.5, "arm_gain": 0.5, "reach_gain": None})
    summary = sensitivity.summarise(rows)
    assert summary["a"] == {"episodes": 3, "object_gain": 0.2, "arm_gain": 0.8, "reach_gain": 0.3}
    assert summary["b"]["reach_gain"] is None  # no episode of b had a reach gain
    assert summary["all"]["episodes"] == 4 and summary["all"]["object_gain"] == pytest.approx(0.35)


def test_the_reach_change_moves_the_tool_point_radially_at_the_same_height_and_pitch():
    from kitchen_sim import kinematics

    joints = np.array([0.4, 0.3, 0.2, 1.2])
    tool, pitch = kinematics.forward(joints)
    radius = np.hypot(tool[0], tool[1])
    near = kinematics.inverse(np.array([radius - 0.01, 0.0, tool[2]]), pitch)
    change = sensitivity.reach_change(joints, 0.01)
    far_tool, far_pitch = kinematics.forward(np.concatenate([near[:1], near[1:4] + change]))
    assert np.hypot(far_tool[0], far_tool[1]) == pytest.approx(radius + 0.01, abs=1e-9)
    assert far_tool[2] == pytest.approx(tool[2], abs=1e-9) and far_pitch == pytest.approx(pitch, abs=1e-9)
    assert change[0] > 0  # reaching farther lowers the upper arm (shoulder forward)
    with pytest.raises(kinematics.UnreachableError):
        sensitivity.reach_change(np.array([0.0, 1.9, -1.5, 0.5]), 0.05)


@pytest.mark.parametrize("args, message", [
    ([], "holds no trained checkpoint"),
    (["--delta", "0.2"], "--delta must be in"),
])
def test_bad_input_is_refused_with_the_problem_named(tmp_path, capsys, args, message):
    run = tmp_path / "run"
    run.mkdir()
    if "--delta" in args:
        (run / "best").mkdir()
    with pytest.raises(SystemExit):
        sensitivity.main([str(run), "--out", str(tmp_path / "s"), *args])
    assert message in capsys.readouterr().err


def test_training_layouts_are_the_first_training_seeds_of_the_manifest(tmp_path):
    import json
    episodes = [{"task": "ball_transport", "seed": s, "split": split}
                for s, split in ((200002, "train"), (200000, "train"), (200001, "val"), (200005, "train"))]
    episodes.append({"task": "lid_opening", "seed": 1, "split": "train"})
    (tmp_path / "manifest.json").write_text(json.dumps({"episodes": episodes}))
    assert sensitivity.training_seeds(tmp_path, "ball_transport", 2) == [200000, 200002]
    with pytest.raises(ValueError, match="holds 3 training episodes of 'ball_transport', asked for 4"):
        sensitivity.training_seeds(tmp_path, "ball_transport", 4)
    with pytest.raises(ValueError, match="has no manifest.json"):
        sensitivity.training_seeds(tmp_path / "nowhere", "ball_transport", 1)


def test_moving_a_prop_the_hand_view_does_not_see_leaves_the_gain_zero(probe_tools):
    """lid_opening's hand view at the closing step looks down at lid A: the plate and lid B,
    far from it, do not enter it, so a hand-view policy's gain for them is 0, for lid A not."""
    views, index, envs = probe_tools
    seed = TUNING.seeds("lid_opening", 1, skip=sensitivity.SEED_SKIP)[0]
    row = sensitivity.probe_episode(HandViewPolicy(), views, index, "lid_opening", seed, envs, delta=0.01,
                                    move=("plate", "lid_b"))
    assert row["object_gain"] == 0


def test_the_probe_replays_the_expert_under_the_runs_protocol(probe_tools):
    views, index, envs = probe_tools
    seed = TUNING.seeds("ball_transport", 1, skip=sensitivity.SEED_SKIP)[0]
    rows = {p: sensitivity.probe_episode(ConstantPolicy(), views, index, "ball_transport", seed, envs,
                                         delta=0.01, protocol=p) for p in (1, 2)}
    assert rows[1]["radius_m"] != rows[2]["radius_m"]  # another layout: the ball lies elsewhere
