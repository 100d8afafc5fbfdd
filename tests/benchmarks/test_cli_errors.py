"""Every bad input to `mgu` ends in exit 2 and one `mgu CMD: error: ...` line, never a traceback."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli import main as cli
from benchmarks.cli.main import MAX_WORKERS, int_in, main
from mgu_policy import checkpoint
from mgu_policy.mgu.config import MGUConfig, save_config
from mgu_policy.variants import build_policy
from tests.mgu_policy.synthetic import SMALL_ARCH, write_dataset


def run_cli(argv: list[str], capsys) -> tuple[int, str]:
    """`main(argv)` in-process: its exit code (argparse's SystemExit included) and its stderr."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


def train(tmp: Path, *extra: str, data: Path | None = None, out: Path | None = None) -> list[str]:
    return ["train", "--data", str(data or tmp / "data"), "--variant", "proposed",
            "--out", str(out or tmp / "run"), "--selection-rollouts", "0", *extra]


def evaluate(tmp: Path, *agent: str, extra: tuple[str, ...] = ()) -> list[str]:
    return ["eval", *agent, "--tasks", "lid_opening", "--rollouts", "1", "--workers", "1",
            "--cache", str(tmp / "cache"), "--out", str(tmp / "eval.json"), *extra]


def existing_file(tmp: Path) -> list[str]:
    (tmp / "taken").write_text("not a folder")
    return train(tmp, out=tmp / "taken")


def file_inside_the_path(tmp: Path) -> list[str]:
    (tmp / "taken").write_text("not a folder")
    return train(tmp, out=tmp / "taken" / "run")


def read_only_out(tmp: Path) -> list[str]:
    return train(tmp, out=_read_only_folder(tmp) / "mgu_run")


def _read_only_folder(tmp: Path) -> Path:
    """A folder this process may not create entries in; root ignores permission bits, but not sysfs."""
    folder = tmp / "read_only"
    folder.mkdir()
    folder.chmod(0o500)
    for candidate in (folder, Path("/sys")):
        try:
            (candidate / "mgu_probe").mkdir()
        except PermissionError:
            return candidate
        except OSError:
            continue
        (candidate / "mgu_probe").rmdir()
    pytest.skip("no read-only folder here: running as root, and /sys accepts new entries")


def truncated_episode(tmp: Path) -> list[str]:
    """A dataset whose first episode is cut in half, with its checksum updated to match."""
    data = write_dataset(tmp / "data", steps=4, train_per_task=1, val_per_task=0)
    manifest = json.loads((data / "manifest.json").read_text())
    entry = manifest["episodes"][0]
    path = data / entry["file"]
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    entry["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    (data / "manifest.json").write_text(json.dumps(manifest))
    return train(tmp, "--epochs", "1", data=data)


def set_epochs_0(tmp: Path) -> list[str]:
    """`--set epochs=0` passes the parser; training refuses it before any work."""
    data = write_dataset(tmp / "data", steps=4, train_per_task=1, val_per_task=0)
    return train(tmp, "--set", "epochs=0", data=data)


def float_latent_dim(tmp: Path) -> list[str]:
    """A checkpoint whose config.json says `latent_dim: 16.0`."""
    run = tmp / "ckpt"
    save_config(MGUConfig(), run / "config.json")
    config = json.loads((run / "config.json").read_text())
    config["latent_dim"] = 16.0
    (run / "config.json").write_text(json.dumps(config))
    (run / "model.safetensors").write_bytes(b"never read: the config is refused first")
    return evaluate(tmp, "--run", str(run))


def foreign_camera(tmp: Path) -> list[str]:
    """A checkpoint trained with a `wrist` camera, which the kitchen does not have."""
    shapes = {"top": (48, 48), "side": (48, 64), "wrist": (48, 64)}
    config = MGUConfig(camera_names=tuple(shapes), image_shapes=shapes, **SMALL_ARCH)
    checkpoint.save(build_policy(config), tmp / "ckpt")
    return evaluate(tmp, "--run", str(tmp / "ckpt"))


def eval_out_is_a_folder(tmp: Path) -> list[str]:
    return ["eval", "--random", "--out", str(tmp)]


no_cuda = pytest.mark.skipif(torch.cuda.is_available(), reason="a CUDA device is present")
CASES: list[tuple[str, Callable[[Path], list[str]], str]] = [
    ("device-cuda", lambda t: train(t, "--device", "cuda"), "use --device cpu"),
    ("device-unknown", lambda t: train(t, "--device", "tpu"), "unknown device 'tpu'"),
    ("out-existing-file", existing_file, "is an existing file; give a folder"),
    ("out-below-a-file", file_inside_the_path, "Not a directory; a part of the path is a file"),
    ("out-read-only", read_only_out, "choose a place you may write to"),
    ("truncated-hdf5", truncated_episode, "fails `mgu validate` (1 bad file(s))"),
    ("eval-every-0", lambda t: train(t, "--eval-every", "0"), "argument --eval-every: must be an integer >= 1"),
    ("epochs-0", lambda t: train(t, "--epochs", "0"), "argument --epochs: must be an integer >= 1, got 0"),
    ("set-epochs-0", set_epochs_0, "epochs must be >= 1 to train a model, got 0"),
    ("selection-rollouts-negative", lambda t: train(t, "--selection-rollouts", "-5"),
     "argument --selection-rollouts: must be an integer >= 0, got -5"),
    ("seed-negative", lambda t: train(t, "--seed", "-1"), "argument --seed: must be an integer from 0"),
    ("set-list-item", lambda t: train(t, "--set", 'encoder_channels=[8, "a", 32]'),
     "MGUConfig.encoder_channels must be a list of integers"),
    ("workers-0", lambda t: evaluate(t, "--expert", extra=("--workers", "0")),
     f"argument --workers: must be an integer from 1 to {MAX_WORKERS}, got 0"),
    ("workers-negative", lambda t: ["demos", "--out", str(t / "d"), "--workers", "-1"],
     "argument --workers: must be an integer from 1"),
    ("workers-too-many", lambda t: ["demos", "--out", str(t / "d"), "--workers", "1000"],
     f"from 1 to {MAX_WORKERS}, got 1000"),
    ("workers-not-a-number", lambda t: ["demos", "--out", str(t / "d"), "--workers", "two"],
     "must be an integer from 1"),
    ("rollouts-0", lambda t: evaluate(t, "--random", extra=("--rollouts", "0")),
     "argument --rollouts: must be an integer >= 1, got 0"),
    ("rollouts-negative-table", lambda t: ["table", "--data", str(t), "--rollouts", "-3"],
     "argument --rollouts: must be an integer >= 1, got -3"),
    ("rollouts-0-occlusion", lambda t: ["occlusion", "--rollouts", "0"], "argument --rollouts"),
    ("train-seeds-0", lambda t: ["table", "--data", str(t), "--train-seeds", "0"], "argument --train-seeds"),
    ("per-task-0", lambda t: ["demos", "--out", str(t / "d"), "--per-task", "0"], "argument --per-task"),
    ("val-per-task-negative", lambda t: ["demos", "--out", str(t / "d"), "--val-per-task", "-1"],
     "argument --val-per-task"),
    ("val-per-task-all", lambda t: ["demos", "--out", str(t / "d"), "--per-task", "2", "--val-per-task", "2"],
     "give a --val-per-task below --per-task"),
    ("config-float-latent-dim", float_latent_dim,
     "config.json is not a valid config: MGUConfig.latent_dim must be an integer (default 16), got 16.0"),
    ("camera-not-in-kitchen", foreign_camera, "camera(s) wrist that the kitchen does not have (available: top"),
    ("unknown-variant", lambda t: ["train", "--data", str(t), "--variant", "nope", "--out", str(t / "r")],
     "argument --variant: invalid choice: 'nope'"),
    ("unknown-task", lambda t: ["eval", "--random", "--tasks", "nope", "--out", str(t / "e.json")],
     "argument --tasks: invalid choice: 'nope'"),
    ("unknown-condition", lambda t: ["eval", "--random", "--condition", "fog", "--out", str(t / "e.json")],
     "argument --condition: invalid choice: 'fog'"),
    ("no-agent", lambda t: ["eval", "--out", str(t / "e.json")], "one of the arguments --run"),
    ("eval-out-folder", eval_out_is_a_folder, "is a folder; give a file path"),
    ("video-without-task", lambda t: ["video", "--run", str(t), "--out", str(t / "v.mp4")],
     "give --episode FILE, or --run RUN with --task T"),
]


@pytest.mark.parametrize("make_argv, phrase", [
    pytest.param(make, phrase, id=name, marks=[no_cuda] if name == "device-cuda" else [])
    for name, make, phrase in CASES])
def test_bad_input_is_one_error_line_and_exit_2(make_argv, phrase, tmp_path, capsys):
    argv = make_argv(tmp_path)
    code, err = run_cli(argv, capsys)
    errors = [line for line in err.splitlines() if "error:" in line]
    assert code == 2, err
    assert len(errors) == 1, err
    assert errors[0].startswith(f"mgu {argv[0]}: error: ")
    assert phrase in errors[0]
    assert "Traceback" not in err


def test_debug_re_raises_the_error(tmp_path, capsys):
    with pytest.raises(ValueError, match="latent_dim must be an integer"):
        main(["--debug", *float_latent_dim(tmp_path)])


def test_a_bug_keeps_its_traceback_and_asks_for_a_report(monkeypatch, capsys):
    def broken(args):
        raise KeyError("a bug")

    monkeypatch.setattr(cli, "cmd_doctor", broken)
    code, err = run_cli(["doctor"], capsys)
    assert code == 1
    assert "Traceback" in err and "KeyError: 'a bug'" in err
    assert err.splitlines()[-1].startswith("mgu doctor: internal error (KeyError): a bug")
    with pytest.raises(KeyError):
        main(["--debug", "doctor"])


def test_interrupt_keeps_its_message_and_exit_130(monkeypatch, capsys):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "cmd_doctor", interrupted)
    code, err = run_cli(["doctor"], capsys)
    assert code == 130
    assert err.strip() == "mgu doctor: interrupted; run the same command again to resume"


@pytest.mark.parametrize("low, high, text, ok", [
    (1, None, "1", True), (1, None, "0", False), (0, None, "0", True), (0, None, "-1", False),
    (1, 64, "64", True), (1, 64, "65", False), (1, None, "1.5", False), (1, None, "x", False)])
def test_int_in_accepts_exactly_its_range(low, high, text, ok):
    parse = int_in(low, high)
    if ok:
        assert parse(text) == int(text)
    else:
        with pytest.raises(Exception, match="must be an integer"):
            parse(text)
