"""A full disk is one clear line and leaves nothing half-written (#35 item 2), with writes that raise ENOSPC."""

import errno
import os
import pathlib

from benchmarks.cli.main import main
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


def test_rerender_on_a_full_disk_keeps_its_partial_to_resume(tmp_path, capsys, monkeypatch):
    """The copies' episode files find no room: one line naming the file, no OUT, no temporary file; the
    same command resumes once there is room again."""
    from kitchen_sim.generate import generate
    from kitchen_sim.validation import validate

    source = tmp_path / "data"
    generate(source, per_task=1, val_per_task=0, tasks=["lid_opening"], workers=1, progress=False)
    argv = ["rerender", "--data", str(source), "--out", str(tmp_path / "copies"), "--copies", "1", "--workers", "1"]
    with monkeypatch.context() as m:
        m.setattr(pathlib.Path, "write_bytes", _enospc)
        line = _one_line(capsys, argv)
    assert "episode_000000" in line and not (tmp_path / "copies").exists()
    assert not list(tmp_path.rglob(".*.tmp"))
    assert main(argv) == 0 and validate(tmp_path / "copies") == {}


def test_convert_on_a_full_disk_leaves_nothing(tmp_path, capsys, monkeypatch):
    import pytest

    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    from tests.kitchen_sim.lerobot_data import write_small_dataset

    data = write_small_dataset(tmp_path / "data")
    monkeypatch.setattr(pq.ParquetWriter, "write_table", _enospc)
    _one_line(capsys, ["convert", "--data", str(data), "--to", "lerobot", "--out", str(tmp_path / "lr")])
    assert not (tmp_path / "lr").exists() and _hidden(tmp_path) == []


def test_export_on_a_full_disk_keeps_the_previous_export(tmp_path, capsys, monkeypatch):
    import shutil

    from mgu_policy.robot.hashing import file_sha256
    from tests.mgu_policy.export_helpers import SMALL_MGU, make_export

    ckpt, previous = make_export("proposed", tmp_path, **SMALL_MGU)
    before = {p.name: file_sha256(p) for p in previous.iterdir()}
    monkeypatch.setattr(shutil, "copyfile", _enospc)  # the weights' copy finds no room
    _one_line(capsys, ["export", "--run", str(ckpt), "--out", str(previous)])
    assert {p.name: file_sha256(p) for p in previous.iterdir()} == before
    assert _hidden(tmp_path) == []


def test_eval_on_a_full_disk_keeps_the_previous_results(tmp_path, capsys, monkeypatch):
    """The results file finds no room: one line, the previous complete results stay as they were, no
    temporary file is left (the rollouts themselves are cached and reused by the rerun)."""
    out = tmp_path / "eval.json"
    argv = ["eval", "--expert", "--tasks", "lid_opening", "--rollouts", "1", "--workers", "1",
            "--cache", str(tmp_path / "cache"), "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    before = out.read_bytes(), out.with_suffix(".md").read_bytes()
    real = pathlib.Path.write_text

    def results_find_no_room(self, *args, **kwargs):  # as a full disk does: opened, truncated, then no room
        if "eval" in self.name:
            open(self, "w").close()
            _enospc()
        return real(self, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "write_text", results_find_no_room)
    monkeypatch.setattr(pathlib.Path, "write_bytes", lambda self, *a, **k: _enospc())
    _one_line(capsys, argv)
    assert (out.read_bytes(), out.with_suffix(".md").read_bytes()) == before
    assert _hidden(tmp_path) == []
