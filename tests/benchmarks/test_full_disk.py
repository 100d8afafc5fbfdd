"""A full disk is one clear line and leaves nothing half-written (#35 item 2), with writes that raise ENOSPC."""

import errno
import os
import pathlib

from benchmarks.cli import main
from tests.mgu_policy.synthetic import write_dataset


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def _one_line(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if "error" in line]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert "No space left on device" in lines[0]
    return lines[0]


def _hidden(root):
    return sorted(p.name for p in pathlib.Path(root).rglob(".*") if p.name != ".mgu.lock")


def test_demos_on_a_full_disk(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(pathlib.Path, "write_bytes", _enospc)  # every episode file's bytes
    line = _one_line(capsys, ["demos", "--out", str(tmp_path / "d"), "--per-task", "2", "--val-per-task", "1",
                              "--tasks", "lid_opening", "--workers", "1"])
    assert "episode_000000.hdf5" in line  # names the file
    assert list((tmp_path / "d").rglob("*.hdf5")) == [] and _hidden(tmp_path / "d") == []


def test_train_on_a_full_disk(tmp_path, capsys, monkeypatch):
    import mgu_policy.checkpoint as checkpoint

    data = write_dataset(tmp_path / "data", steps=4, train_per_task=1, val_per_task=0)
    real = checkpoint.atomic_write

    def weights_on_a_full_disk(path, write, binary=False):  # the weights' bytes find no room
        return real(path, lambda f: _enospc() if path.name == "model.safetensors" else write(f), binary)

    monkeypatch.setattr(checkpoint, "atomic_write", weights_on_a_full_disk)
    line = _one_line(capsys, ["train", "--data", str(data), "--variant", "proposed", "--out", str(tmp_path / "run"),
                              "--selection-rollouts", "0", "--epochs", "1", "--set", "encoder_channels=[4, 8, 8]"])
    assert "model.safetensors" in line
    assert _hidden(tmp_path / "run") == [] and not (tmp_path / "run" / "last" / "model.safetensors").exists()


def test_the_lock_on_a_full_disk_names_its_file(tmp_path, capsys, monkeypatch):
    import kitchen_sim.lock as lock

    monkeypatch.setattr(lock.json, "dump", _enospc)  # the lock's few bytes find no room
    line = _one_line(capsys, ["demos", "--out", str(tmp_path / "d"), "--per-task", "2", "--val-per-task", "1",
                              "--tasks", "lid_opening", "--workers", "1"])
    assert ".mgu.lock" in line and not (tmp_path / "d" / ".mgu.lock").exists()
