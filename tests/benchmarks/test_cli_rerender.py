"""`mgu rerender`: randomised copies that `mgu validate` accepts and `mgu train` reads; bad input is one
line naming the problem and the fix, exit 2."""

from __future__ import annotations

import json

import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli.main import main
from mgu_policy.training.data import load_split, read_meta


def test_copies_are_validated_and_read_for_training(small_dataset, tmp_path, capsys):
    out = tmp_path / "copies"
    argv = ["rerender", "--data", str(small_dataset), "--out", str(out), "--copies", "2", "--camera-deg", "2",
            "--camera-cm", "1", "--light", "0.3", "--colours", "0.1", "--distractors", "2", "--seed", "3"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["episodes"] == 2 * 10 and summary["rendered"] == 20
    assert main(["validate", "--data", str(out)]) == 0
    assert "20/20 episodes sound" in capsys.readouterr().out
    train, val = load_split(out, "train"), load_split(out, "val")
    assert (len(train), len(val)) == (10, 10)
    assert read_meta(out).camera_names == read_meta(small_dataset).camera_names
    config = json.loads((out / "rerender_config.json").read_text())
    assert config["args"]["camera_deg"] == 2.0 and config["command"].startswith("mgu rerender")
    assert main(argv) == 0  # the same command again: already complete, nothing rendered
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["already_done"] is True


def test_a_short_training_run_reads_the_copies(small_dataset, tmp_path, capsys):
    out = tmp_path / "copies"
    assert main(["rerender", "--data", str(small_dataset), "--out", str(out), "--light", "0.2", "--workers", "1"]) == 0
    run = tmp_path / "run"
    assert main(["train", "--data", str(out), "--variant", "mgu_only", "--out", str(run), "--epochs", "1",
                 "--selection-rollouts", "0"]) == 0
    assert (run / "best").is_dir()


@pytest.mark.parametrize("option, value, message", [
    ("--light", "1.5", "argument --light: must be from 0 to 0.9, got 1.5"),
    ("--camera-deg", "nan", "argument --camera-deg: must be from 0 to 20 degrees, got nan"),
    ("--camera-cm", "two", "argument --camera-cm: must be a number in cm, got 'two'"),
    ("--distractors", "9", "argument --distractors: must be an integer from 0 to 8, got 9"),
    ("--copies", "0", "argument --copies: must be an integer >= 1, got 0"),
])
def test_out_of_range_options_are_refused_at_parse_time(tmp_path, capsys, option, value, message):
    with pytest.raises(SystemExit) as exit_:
        main(["rerender", "--data", str(tmp_path), "--out", str(tmp_path / "x"), option, value])
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err


def test_bad_folders_are_one_line_errors_with_the_fix(small_dataset, tmp_path, capsys):
    assert main(["rerender", "--data", str(tmp_path / "none"), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mgu rerender: error: ") and "is not a dataset (make one with `mgu demos" in err
    assert len(err.splitlines()) == 1
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "a.txt").write_text("x")
    assert main(["rerender", "--data", str(small_dataset), "--out", str(tmp_path / "used")]) == 2
    assert "already holds files (and not this rerender); give --out a new folder" in capsys.readouterr().err
