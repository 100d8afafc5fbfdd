"""Larger images of the same kitchen (`mgu demos --image-scale`): the same physics and actions, the
same field of view in more pixels, one scale per dataset, and a policy trained on them evaluated at
its own size."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim.dataset import read_manifest
from kitchen_sim.generate import generate
from kitchen_sim.image_scale import camera_shapes, image_scale_of
from kitchen_sim.recording import record_episode
from kitchen_sim.rerender import rerender
from kitchen_sim.seeds import DEMO
from kitchen_sim.validation import check_episode, validate
from kitchen_sim.visual import VisualRanges


def test_scales_multiply_every_side_and_invert():
    assert camera_shapes() == C.CAMERA_SHAPES
    assert camera_shapes(2) == {"top": (96, 96), "side": (96, 128), "hand": (96, 128)}
    assert camera_shapes(1.5)["side"] == (72, 96)
    for scale in (0.5, 1.0, 1.5, 2.0):
        assert image_scale_of(camera_shapes(scale)) == scale


@pytest.mark.parametrize("bad, words", [(0, "must be in"), (-1, "must be in"), (4.5, "must be in"),
                                        (float("nan"), "must be in"), (1.3, "not whole, even pixels"),
                                        (0.125, "not whole, even pixels"), (1.0625, "not whole, even pixels")])
def test_a_scale_that_is_not_whole_pixels_or_out_of_range_is_refused(bad, words):
    with pytest.raises(ValueError, match=words):
        camera_shapes(bad)


def test_shapes_that_are_not_the_kitchen_at_one_scale_are_refused():
    with pytest.raises(ValueError, match="not the kitchen's"):
        image_scale_of({"top": (96, 96), "side": (48, 64), "hand": (48, 64)})
    assert image_scale_of({"side": (72, 96)}) == 1.5  # a policy of some of the cameras
    with pytest.raises(ValueError, match="must be of the kitchen's cameras"):
        image_scale_of({"wrist": (48, 64)})
    with pytest.raises(ValueError, match="must be of the kitchen's cameras"):
        image_scale_of({})


def test_a_larger_image_is_the_same_view_and_the_same_physics(env_pool):
    task, seed = "ball_transport", DEMO.first("ball_transport")
    small, large = env_pool.get(task), env_pool.get(task, 2.0)
    assert large.observation_space["pixels"]["side"].shape == (96, 128, 3)
    (a, _), (b, _) = small.reset(seed=seed), large.reset(seed=seed)
    for cam in C.CAMERAS:
        h, w = C.CAMERA_SHAPES[cam]
        assert b["pixels"][cam].shape == (2 * h, 2 * w, 3)
        pooled = b["pixels"][cam].astype(float).reshape(h, 2, w, 2, 3).mean(axis=(1, 3))
        # the same scene framed the same way: 2x2-averaged, it is close to the small image
        # (edges differ by anti-aliasing only), while another camera's image is far from it
        assert np.abs(pooled - a["pixels"][cam]).mean() < 6.0
    other = b["pixels"]["hand"].astype(float).reshape(48, 2, 64, 2, 3).mean(axis=(1, 3))
    assert np.abs(other - a["pixels"]["side"]).mean() > 20.0
    one = record_episode(task, seed, render=False, envs=env_pool)
    two = record_episode(task, seed, render=False, envs=env_pool, image_scale=2.0)
    assert np.array_equal(one.action, two.action) and np.array_equal(one.sim_qpos, two.sim_qpos)


def test_a_large_image_dataset_records_its_scale_validates_and_keeps_it(tmp_path):
    data = tmp_path / "large"
    summary = generate(data, per_task=2, val_per_task=1, tasks=["ball_transport"], workers=1, progress=False,
                       image_scale=1.5)
    assert summary["image_scale"] == 1.5 and summary["episodes"] == 2
    manifest = read_manifest(data)
    assert validate(data) == {} and manifest["image_scale"] == 1.5 and manifest["cameras"]["side"]["width"] == 96
    files = sorted(data.glob("*/episode_*.hdf5"))
    with h5py.File(files[0]) as f:
        assert f.attrs["image_scale"] == 1.5 and f["observations/images/top"].shape[1:] == (72, 72, 3)
    assert check_episode(files[0], image_scale=1.0), "at the benchmark's size the file is wrong"
    with pytest.raises(ValueError, match="recorded with noise 0.0 rad, image scale 1.5, not noise 0.0 rad;"):
        generate(data, per_task=2, val_per_task=1, tasks=["ball_transport"], workers=1, progress=False)
    assert sorted(data.glob("*/episode_*.hdf5")) == files, "a refused run deletes nothing"
    with h5py.File(files[0], "a") as f:
        f.attrs["image_scale"] = 9.0  # a scale this code does not know (a later version's, say)
    with pytest.raises(ValueError, match="image scale 9, not noise 0.0 rad, image scale 1.5"):
        generate(data, per_task=2, val_per_task=1, tasks=["ball_transport"], workers=1, progress=False,
                 image_scale=1.5)
    assert sorted(data.glob("*/episode_*.hdf5")) == files, "nor does one that meets an unknown scale"
    with h5py.File(files[0], "a") as f:
        f.attrs["image_scale"] = 1.5
    copies = tmp_path / "copies"
    rerender(data, copies, VisualRanges(), copies=1, workers=1, progress=False)
    assert validate(copies) == {} and read_manifest(copies)["image_scale"] == 1.5  # a copy keeps its size


@pytest.mark.parametrize("bad", ["0", "1.3", "nan", "big"])
def test_the_command_line_refuses_a_bad_scale(bad, tmp_path, capsys):
    from benchmarks.cli.main import main

    with pytest.raises(SystemExit) as exit_:
        main(["demos", "--out", str(tmp_path / "d"), "--image-scale", bad])
    assert exit_.value.code == 2 and "--image-scale" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


@pytest.mark.slow
def test_a_policy_trained_on_large_images_is_selected_and_evaluated_at_its_size(tmp_path):
    from benchmarks.protocol.agents import make_agent
    from benchmarks.protocol.labels import result_labels
    from benchmarks.protocol.rollout import evaluate
    from benchmarks.study.table import train_row

    data = tmp_path / "large"
    generate(data, per_task=2, val_per_task=1, tasks=["lid_opening"], workers=1, progress=False, image_scale=0.5)
    # one epoch with a closed-loop selection check: the selection rollouts render at 24x24 and 24x32
    run = train_row(data, "mgu_only", tmp_path / "run", 1, 0, "cpu", 1, 1)
    agent = make_agent(f"run:{run}")
    assert agent.image_scale == 0.5 and agent.policy.config.image_shapes["side"] == (24, 32)
    results = evaluate(f"run:{run}", ["lid_opening"], 1, cache=tmp_path / "cache", progress=False)
    assert len(results) == 1 and results[0]["steps"] > 0 and "error" not in results[0]
    assert result_labels(f"run:{run}")["image_scale"] == 0.5  # its result files say so
    assert "image_scale" not in result_labels("expert")
