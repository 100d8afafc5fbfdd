"""The robustness suite: visual conditions are pure functions of the seed, the same for every
model, cached apart, and `mgu robustness` writes its table and plot (or names what is missing)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli.main import main
from benchmarks.protocol.agents import make_agent
from benchmarks.protocol.conditions import (
    VISUAL_CONDITIONS,
    check_condition,
    condition_names,
    visual_condition_names,
    visual_perturbation,
)
from benchmarks.protocol.rollout import plan_rollouts, run_rollout
from benchmarks.study import scoring
from kitchen_sim import TASK_NAMES
from kitchen_sim import constants as C
from kitchen_sim.env import KitchenEnv


def test_every_family_has_several_sizes_and_the_occlusion_list_is_unchanged():
    families = {}
    for c in VISUAL_CONDITIONS.values():
        families.setdefault(c.family, []).append(c.size)
        check_condition(c.name)
    assert set(families) == {"camera_rot", "camera_shift", "light", "colours", "distractors"}
    assert all(len(sizes) >= 3 and sizes == sorted(sizes) for sizes in families.values())
    assert not set(visual_condition_names()) & set(condition_names())
    with pytest.raises(ValueError, match="visual conditions: camera_rot_1deg"):
        check_condition("camera_rot_3deg")


@pytest.mark.parametrize("name", visual_condition_names())
def test_a_condition_is_a_pure_function_of_the_seed(name):
    assert visual_perturbation(name, 1_000_000) == visual_perturbation(name, 1_000_000)
    assert visual_perturbation(name, 1_000_000) != visual_perturbation(name, 1_000_001)
    assert not visual_perturbation(name, 1_000_000).nominal


def test_sizes_of_a_family_differ_in_size_only():
    small, large = (visual_perturbation(f"camera_rot_{d}deg", 1_000_003) for d in (1, 4))
    for cam in C.CAMERAS:
        a, b = np.array(small.cameras[cam].rotation), np.array(large.cameras[cam].rotation)
        assert np.linalg.norm(a) == pytest.approx(math.radians(1))
        assert np.allclose(b, 4 * a)
    assert abs(visual_perturbation("light_50pct", 7).light.scale - 1) == pytest.approx(0.5)
    assert len(visual_perturbation("distractors_6", 7).distractors) == 6


def test_every_model_meets_the_same_perturbed_episode():
    env = KitchenEnv("pan_transport")
    try:
        seen = {spec: run_rollout(make_agent(spec), env, 1_010_000, "camera_rot_2deg", record_frames=True)
                for spec in ("expert", "random")}
        nominal = run_rollout(make_agent("random"), env, 1_010_000, "none", record_frames=True)
    finally:
        env.close()
    first = {spec: r["frames"][0] for spec, r in seen.items()}
    for cam in C.CAMERAS:
        assert np.array_equal(first["expert"][cam], first["random"][cam])
        assert not np.array_equal(first["random"][cam], nominal["frames"][0][cam])
    assert seen["expert"]["actions"] != seen["random"]["actions"]
    assert seen["expert"]["condition"] == "camera_rot_2deg"


def test_each_condition_has_a_cache_folder_of_its_own(tmp_path):
    conditions = ["none", *visual_condition_names()]
    jobs, cached = plan_rollouts("random", ["lid_opening"], 1, conditions, cache=tmp_path)
    assert not cached and len(jobs) == len(conditions)
    folders = [job[4].split("/")[-3] for job in jobs]
    assert folders == conditions
    import benchmarks.protocol.conditions as table  # in the protocol wing, whose every file the code hash reads

    assert Path(table.__file__).parent.name == "protocol"


def _robustness(tmp_path, *variants: str, conditions=("camera_rot_1deg", "camera_rot_4deg", "light_30pct")):
    return ["robustness", "--runs", str(tmp_path / "runs"), "--variants", *variants, "--conditions", *conditions,
            "--rollouts", "1", "--workers", "1", "--cache", str(tmp_path / "cache"),
            "--out", str(tmp_path / "results" / "robustness")]


def test_the_suite_writes_a_table_with_intervals_a_plot_and_names_missing_rows(tmp_path, capsys, monkeypatch):
    (tmp_path / "runs" / "mgu_only_seed0" / "best").mkdir(parents=True)  # as good as trained here
    asked = []

    def fake_evaluate(spec, tasks, rollouts, conditions, **kwargs):
        asked.append(list(conditions))
        return [{"condition": c, "task": t, "success": c == "none" or (c == "camera_rot_1deg" and t == tasks[0])}
                for c in conditions for t in tasks]

    monkeypatch.setattr(scoring, "evaluate", fake_evaluate)
    assert main(_robustness(tmp_path, "proposed", "mgu_only")) == 0
    assert asked == [["none", "camera_rot_1deg", "camera_rot_4deg", "light_30pct"]] * 2  # the row, the expert
    err = capsys.readouterr().err
    assert f"no trained proposed model in {tmp_path / 'runs' / 'proposed_seed0'}" in err
    out = tmp_path / "results" / "robustness"
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["rows"]["mgu_only"]["none"]["k"] == len(TASK_NAMES)
    assert record["rows"]["mgu_only"]["camera_rot_1deg"]["k"] == 1
    assert record["sizes"]["camera_rot_4deg"] == {"family": "camera_rot", "size": 4, "unit": "deg"}
    md = out.with_suffix(".md").read_text()
    assert "| camera_rot_1deg | 1/5 [4–62] |" in md and "| none | 5/5 [57–100] |" in md
    assert "| Condition | MGU only | expert (privileged) |" in md  # the reference row beside the learned one
    assert "Missing (no trained model): Proposed" in md
    assert out.with_suffix(".png").stat().st_size > 5_000
    assert (tmp_path / "results" / "robustness_config.json").is_file()
    assert record["protocol_version"] and record["track"] == "vision"


def test_no_trained_row_or_an_unknown_condition_is_an_error(tmp_path, capsys):
    assert main(_robustness(tmp_path, "proposed")) == 2
    assert "mgu robustness: error: none of the requested rows (proposed)" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main(_robustness(tmp_path, "proposed", conditions=("blank_top",)))
    assert exit_.value.code == 2
    assert "invalid choice: 'blank_top'" in capsys.readouterr().err


def test_eval_and_video_accept_a_visual_condition(tmp_path):
    from benchmarks.cli.main import parse_args

    args = parse_args(["eval", "--random", "--condition", "light_30pct", "--out", str(tmp_path / "r.json")])
    assert args.condition == "light_30pct"
    args = parse_args(["video", "--run", "RUN", "--task", "lid_opening", "--condition", "distractors_3",
                       "--out", str(tmp_path / "v.gif")])
    assert args.condition == "distractors_3"


def test_a_protocol_2_env_meets_distractors_placed_around_its_own_layout():
    from benchmarks.protocol.conditions import VISUAL_STREAM, with_condition
    from kitchen_sim.env import KitchenEnv
    from kitchen_sim.protocols import episode_layout
    from kitchen_sim.visual import VisualRanges

    seed = 2_000_004
    env = KitchenEnv("ball_transport", protocol=2)
    try:
        _, options = with_condition(env, "distractors_6", seed)
    finally:
        env.close()
    expected = VisualRanges(distractors=6).sample([seed, VISUAL_STREAM], exact=True, layout=episode_layout(2, seed))
    assert options["visual"] == expected
    assert visual_perturbation("distractors_6", seed, protocol=1) != expected  # protocol 1's stay as they were
