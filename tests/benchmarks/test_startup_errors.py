"""Start-up errors are one line each (#35 items 8, 9 in part): an over-long path, MUJOCO_GL=bogus, an
episode file without its datasets, a metrics.jsonl of the wrong shape; a failed train leaves no folder."""

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from benchmarks.cli.main import main
from mgu_policy.robot.hashing import file_sha256
from tests.mgu_policy.synthetic import write_dataset

REPO = Path(__file__).resolve().parents[2]


def one_error_line(capsys, argv) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if "error" in line]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_a_name_over_the_file_systems_limit(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["demos", "--out", str(tmp_path / ("a" * 300)), "--per-task", "2"])
    assert stop.value.code == 2
    assert "File name too long; give a shorter path" in capsys.readouterr().err


def test_an_unknown_gl_backend_is_one_line_before_anything_runs():
    env = dict(os.environ, MUJOCO_GL="bogus")
    done = subprocess.run([sys.executable, "-m", "benchmarks.cli.entry", "doctor"], env=env, cwd=REPO,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().splitlines() == [
        "mgu: error: MUJOCO_GL='bogus' is not a GL backend MuJoCo knows; set MUJOCO_GL=egl or MUJOCO_GL=osmesa "
        "(or unset it, and one is chosen), then run `mgu doctor`"]


def test_an_episode_without_its_action_dataset_and_no_folder_left(tmp_path, capsys):
    data = write_dataset(tmp_path / "data", steps=4, train_per_task=1, val_per_task=0)
    manifest = json.loads((data / "manifest.json").read_text())
    entry = manifest["episodes"][0]
    with h5py.File(data / entry["file"], "a") as f:
        del f["action"]
    entry["sha256"] = file_sha256(data / entry["file"])
    (data / "manifest.json").write_text(json.dumps(manifest))
    line = one_error_line(capsys, ["train", "--data", str(data), "--variant", "proposed", "--out",
                                   str(tmp_path / "run"), "--selection-rollouts", "0"])
    assert "fails `mgu validate`" in line and "no dataset action" in line
    assert not (tmp_path / "run").exists()  # not a folder holding only train_command.json


def test_train_refuses_what_validate_rejects(tmp_path, capsys):
    """Actions holding NaN pass the loader's shape checks; `mgu validate` rejects them, so train does."""
    from benchmarks.cli.main import main

    data = write_dataset(tmp_path / "data", steps=4, train_per_task=1, val_per_task=0)
    manifest = json.loads((data / "manifest.json").read_text())
    entry = manifest["episodes"][2]
    with h5py.File(data / entry["file"], "a") as f:
        f["action"][1, 0] = float("nan")
    entry["sha256"] = file_sha256(data / entry["file"])
    (data / "manifest.json").write_text(json.dumps(manifest))
    assert main(["validate", "--data", str(data)]) == 1
    capsys.readouterr()
    line = one_error_line(capsys, ["train", "--data", str(data), "--variant", "proposed", "--out",
                                   str(tmp_path / "run"), "--selection-rollouts", "0"])
    assert f"{entry['file']}: action holds NaN/inf" in line and "nothing was trained" in line
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("body", ["[1, 2]", '{"epoch": "one"}', "3"])
def test_a_metrics_file_of_the_wrong_shape(tmp_path, capsys, body):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.jsonl").write_text(body + "\n")
    line = one_error_line(capsys, ["report", "--run", str(tmp_path / "run"), "--out", str(tmp_path / "c.png")])
    assert "is not an epoch's record" in line
    assert not (tmp_path / "c.png").exists()


def test_validate_on_an_unfinished_rerender_points_at_rerender(tmp_path, capsys):
    (tmp_path / "copies.partial").mkdir()
    line = one_error_line(capsys, ["validate", "--data", str(tmp_path / "copies.partial")])
    assert "unfinished `mgu rerender` output" in line and "mgu demos" not in line


def test_a_killed_conversions_partial_folder_is_cleaned_by_the_next_run(small_dataset, tmp_path):
    pytest.importorskip("pyarrow")
    from kitchen_sim.lerobot import convert

    stale = tmp_path / ".lr.abc123.partial"
    (stale / "data").mkdir(parents=True)
    convert(small_dataset, tmp_path / "lr", progress=False)
    assert not stale.exists() and (tmp_path / "lr" / "meta" / "info.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lr"]  # no lock or partial left beside it


def test_an_interrupted_convert_does_not_promise_a_resume(small_dataset, tmp_path, capsys, monkeypatch):
    import kitchen_sim.lerobot.conversion as conversion

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(conversion, "_convert", interrupted)
    assert main(["convert", "--data", str(small_dataset), "--to", "lerobot", "--out", str(tmp_path / "lr")]) == 130
    err = capsys.readouterr().err
    assert "convert from the start" in err and "resume" not in err
