"""A rerun never shrinks or reshuffles a dataset; a manifest of the wrong shape is one clear error (#35 items 1, 6)."""

from __future__ import annotations

import shutil

import pytest

import kitchen_sim  # noqa: F401  (before mujoco)
from kitchen_sim.dataset import MANIFEST, read_manifest
from kitchen_sim.generate import generate
from kitchen_sim.validation import validate


@pytest.fixture(scope="module")
def two_per_task(tmp_path_factory):
    root = tmp_path_factory.mktemp("rerun") / "d"
    generate(root, per_task=2, val_per_task=1, workers=1, progress=False)
    return root


@pytest.fixture
def copy(two_per_task, tmp_path):
    return shutil.copytree(two_per_task, tmp_path / "copy")


def test_a_partial_rerun_with_another_size_is_refused_and_changes_nothing(copy):
    before = (copy / MANIFEST).read_bytes()
    files = sorted(p.relative_to(copy) for p in copy.rglob("*.hdf5"))
    with pytest.raises(ValueError, match="holds 2 episodes of lid_opening \\(1 validation\\).*asks for 3"):
        generate(copy, per_task=3, val_per_task=1, tasks=["lid_opening"], workers=1, progress=False)
    assert (copy / MANIFEST).read_bytes() == before
    assert sorted(p.relative_to(copy) for p in copy.rglob("*.hdf5")) == files
    assert validate(copy) == {}


def test_a_rerun_of_one_task_keeps_every_other_tasks_episodes_and_splits(copy, two_per_task):
    generate(copy, per_task=2, val_per_task=1, tasks=["lid_opening"], workers=1, progress=False)
    assert read_manifest(copy)["episodes"] == read_manifest(two_per_task)["episodes"]
    assert validate(copy) == {}


@pytest.mark.parametrize("body, message", [
    ("null", "must hold a JSON object"), ("[1, 2]", "must hold a JSON object"),
    ('{"schema_version": 1}', "'episodes' must be a list"),
    ('{"episodes": [{"file": null}]}', "episode 0 must be an object with a 'file'"),
    ('{"episodes": [{"file": "../../etc/passwd"}]}', "leaves the dataset folder"),
    ('{"episodes": [{"file": "/etc/passwd"}]}', "leaves the dataset folder"),
])
def test_a_manifest_of_the_wrong_shape_is_one_line_everywhere(copy, body, message, capsys):
    from benchmarks.cli.main import main
    from mgu_policy.training.data import read_manifest as policy_manifest

    (copy / MANIFEST).write_text(body)
    with pytest.raises(ValueError, match=message):
        read_manifest(copy)
    with pytest.raises(ValueError):
        policy_manifest(copy)
    code = main(["validate", "--data", str(copy)])
    err = capsys.readouterr().err
    assert code != 0 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("argv", [
    lambda d: ["train", "--data", str(d), "--variant", "proposed", "--out", str(d)],
    lambda d: ["train", "--data", str(d), "--variant", "proposed", "--out", str(d / "runs" / "r")],
    lambda d: ["convert", "--data", str(d), "--to", "lerobot", "--out", str(d / "lr")],
], ids=["train-into-data", "train-below-data", "convert-below-data"])
def test_outputs_never_land_inside_inputs(copy, argv, capsys):
    from benchmarks.cli.main import main

    before = sorted(p.relative_to(copy) for p in copy.rglob("*"))
    assert main(argv(copy)) == 2
    err = capsys.readouterr().err
    assert "inside it; give a folder beside the dataset" in err and "Traceback" not in err
    assert sorted(p.relative_to(copy) for p in copy.rglob("*")) == before


def test_small_faults_of_item_11(tmp_path, capsys):
    import numpy as np

    from benchmarks.cli.main import main
    from kitchen_sim.layout import sample_layout

    layout = sample_layout(np.random.default_rng(0), -0.0)  # a layout spread of -0 is 0, not a numpy error
    assert layout == sample_layout(np.random.default_rng(0), 0.0)
    for command in (["robustness", "--help"], ["rerender", "--help"]):
        with pytest.raises(SystemExit):
            main(command)
    out = capsys.readouterr().out
    flat = " ".join(out.split())  # help text wraps lines
    assert "%%" not in flat and "95 % intervals" in flat
    assert "0 to 20" in flat and "0 to 10" in flat and "0 to 0.9" in flat  # rerender's limits in its help
