"""`kill -9` in the middle of `mgu demos` or `mgu train`: what is left is the previous complete
state or nothing visible, and the same command run again ends with files sha256-identical to a
run that was never killed (#35's goal)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from mgu_policy.robot.hashing import file_sha256
from tests.mgu_policy.synthetic import write_dataset


def _run(argv: list[str]) -> None:
    done = subprocess.run([sys.executable, "-m", "benchmarks.cli.main", *argv], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]


def _killed_when(argv: list[str], ready, timeout: float = 120) -> None:
    """Start `mgu ARGV`, SIGKILL it once `ready()` holds (or it ends first)."""
    proc = subprocess.Popen([sys.executable, "-m", "benchmarks.cli.main", *argv],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    start = time.monotonic()
    while proc.poll() is None and not ready() and time.monotonic() - start < timeout:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()


def _hashes(root: Path, pattern: str) -> dict[str, str]:
    return {p.relative_to(root).as_posix(): file_sha256(p) for p in sorted(root.rglob(pattern))
            if not p.name.startswith(".")}


def test_demos_killed_mid_run_then_rerun_equals_a_clean_run(tmp_path):
    argv = ["demos", "--per-task", "3", "--val-per-task", "1", "--workers", "1", "--tasks", "lid_opening"]
    _run([*argv, "--out", str(tmp_path / "clean")])
    out = tmp_path / "killed"
    _killed_when([*argv, "--out", str(out)], lambda: len(list(out.rglob("episode_*.hdf5"))) >= 1)
    assert not (out / "manifest.json").exists()  # an unfinished dataset is not presented as one
    _run([*argv, "--out", str(out)])
    assert not list(out.rglob(".*.tmp"))  # the rerun removed what a killed write left
    clean = _hashes(tmp_path / "clean", "*.hdf5")
    assert len(clean) == 3 and _hashes(out, "*.hdf5") == clean
    episodes = lambda root: [{k: e[k] for k in ("file", "sha256", "split")}  # noqa: E731
                             for e in json.loads((root / "manifest.json").read_text())["episodes"]]
    assert episodes(out) == episodes(tmp_path / "clean")


def _epochs_done(run: Path) -> int:
    try:
        return len((run / "metrics.jsonl").read_text().splitlines())
    except OSError:
        return 0


def test_train_killed_mid_run_then_rerun_equals_a_clean_run(tmp_path):
    data = write_dataset(tmp_path / "data", steps=6, train_per_task=2, val_per_task=1)
    argv = ["train", "--data", str(data), "--variant", "proposed", "--epochs", "6", "--selection-rollouts", "0",
            "--keep", "final", "--set", "encoder_channels=[4, 8, 8]", "--set", "encoder_fc=[32, 16]",
            "--set", "batch_size=4"]
    _run([*argv, "--out", str(tmp_path / "clean")])
    run = tmp_path / "killed"
    _killed_when([*argv, "--out", str(run)], lambda: _epochs_done(run) >= 2)
    assert not (run / "summary.json").exists()  # killed before the end (perhaps mid-write: a .tmp may stay)
    _run([*argv, "--out", str(run)])
    assert not list(run.rglob(".*.tmp"))  # the rerun removed what the killed write left
    for name in ("best/model.safetensors", "last/model.safetensors"):
        assert file_sha256(run / name) == file_sha256(tmp_path / "clean" / name), name


def test_a_run_started_again_removes_the_temporary_files_a_killed_write_left(tmp_path):
    from mgu_policy.training.loop import train

    data = write_dataset(tmp_path / "data", steps=4, train_per_task=1, val_per_task=1)
    run = tmp_path / "run"
    small = {"encoder_channels": [4, 8, 8], "encoder_fc": [32, 16], "batch_size": 4}
    train(data, "proposed", run, epochs=1, overrides=small, progress=False)
    stale = [run / "training_state" / ".state.pt.x1.tmp", run / "last" / ".model.safetensors.x2.tmp",
             run / ".metrics.jsonl.x3.tmp"]
    for path in stale:
        path.write_bytes(b"half")
    train(data, "proposed", run, epochs=2, overrides=small, progress=False)
    assert not any(p.exists() for p in stale)
