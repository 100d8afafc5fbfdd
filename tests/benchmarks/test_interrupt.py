"""Ctrl-C stops `mgu demos` promptly and cleanly, a rerun completes, and two runs on one folder
are refused."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from kitchen_sim.lock import LockedError, folder_lock
from kitchen_sim.validation import check_episode, validate


def _demos(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "benchmarks.cli.main", "demos", "--out", str(out), "--per-task", "4",
            "--val-per-task", "1", "--workers", "2", "--tasks", "ball_transport", "lid_transport", *extra]


def _as_in_a_terminal() -> None:
    """Ctrl-C's default action in the child: a shell without job control (CI, `cmd &`) starts
    background commands with SIGINT ignored, and Python then never raises KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_sigint_to_demos_with_two_workers_stops_within_10_s_and_a_rerun_completes(tmp_path):
    out = tmp_path / "data"
    env = dict(os.environ, LP_NUM_THREADS="1")
    proc = subprocess.Popen(_demos(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True,
                            preexec_fn=_as_in_a_terminal)
    deadline = time.monotonic() + 120
    while not list(out.glob("*/episode_*.hdf5")) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert proc.poll() is None, "still working when interrupted"
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 10, "Ctrl-C took too long"
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    files = list(out.rglob("*"))
    assert not [p for p in files if p.name.endswith(".tmp")], "no temporary file left"
    assert not (out / ".mgu.lock").exists()
    episodes = list(out.glob("*/episode_*.hdf5"))
    assert episodes and all(not check_episode(p) for p in episodes), "every file there is whole"
    with pytest.raises(FileNotFoundError, match=r"did not finish \(\d+ episode file\(s\), all sound\); run `mgu demos"):
        validate(out)
    done = subprocess.run(_demos(out), capture_output=True, env=env, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert validate(out) == {}


def test_a_second_run_on_a_locked_folder_is_refused_naming_the_first(tmp_path):
    with folder_lock(tmp_path, "mgu demos --out X"):
        with pytest.raises(LockedError, match=rf"mgu demos --out X \(pid {os.getpid()}"):
            with folder_lock(tmp_path, "another"):
                pass
    with folder_lock(tmp_path, "after"):  # released on exit
        pass


def test_a_run_told_to_wait_takes_the_lock_once_its_holder_lets_go(tmp_path, monkeypatch, capsys):
    import kitchen_sim.lock as lock

    monkeypatch.setattr(lock, "POLL_S", 0.1)
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from kitchen_sim.lock import folder_lock\n"
                               "with folder_lock(sys.argv[1], 'the first run'):\n print('held', flush=True)\n"
                               " time.sleep(1.5)", str(tmp_path)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline() == "held\n"
    held = time.monotonic()
    with pytest.raises(LockedError, match="the first run"):  # too short a wait: refused, naming it
        with folder_lock(tmp_path, "me", wait_s=0.3):
            pass
    with folder_lock(tmp_path, "me", wait_s=30) as path:
        assert time.monotonic() - held > 1.0, "taken only after the holder let go (it holds it 1.5 s)"
        assert json.loads(path.read_text())["what"] == "me"
    assert "waiting up to 30 s for the lock" in capsys.readouterr().err
    holder.wait()


def test_a_lock_left_by_a_dead_process_is_taken_over(tmp_path):
    import socket

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    (tmp_path / ".mgu.lock").write_text(json.dumps({"pid": int(dead.stdout), "host": socket.gethostname()}))
    with folder_lock(tmp_path, "me") as path:
        assert json.loads(path.read_text())["pid"] == os.getpid()


def test_a_lock_from_another_host_is_taken_over_only_by_a_later_attempt_of_the_same_work(tmp_path):

    lost = {"pid": 1, "host": "a-node-that-was-lost", "what": "training", "attempt_of": "mgu-train-x-1234"}
    (tmp_path / ".mgu.lock").write_text(json.dumps(lost))
    for other_work in (None, "mgu-train-x-5678"):  # pid 1 lives there, for all this host can tell
        with pytest.raises(LockedError, match="a-node-that-was-lost"):
            with folder_lock(tmp_path, "me", attempt_of=other_work):
                pass
    with folder_lock(tmp_path, "me", attempt_of="mgu-train-x-1234") as path:
        assert json.loads(path.read_text())["pid"] == os.getpid()
    assert not path.exists()
