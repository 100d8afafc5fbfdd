"""Episode files: a tiny generated dataset validates; damage of every kind is caught; an
interrupted generation resumes into a sound dataset; `mgu validate` fails on a bad one."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import TASK_NAMES
from kitchen_sim import constants as C
from kitchen_sim.dataset import MANIFEST, read_manifest
from kitchen_sim.generate import generate
from kitchen_sim.seeds import DEMO
from kitchen_sim.validation import validate


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """One expert episode per task, generated once for the module (read-only: copy to damage)."""
    root = tmp_path_factory.mktemp("data") / "tiny"
    summary = generate(root, per_task=1, val_per_task=0, workers=1, progress=False)
    assert summary["episodes"] == len(TASK_NAMES)
    return root


@pytest.fixture
def copy(dataset, tmp_path) -> Path:
    dst = tmp_path / "copy"
    shutil.copytree(dataset, dst)
    return dst


def _files(root: Path) -> list[str]:
    return [e["file"] for e in read_manifest(root)["episodes"]]


def test_generated_dataset_is_valid_and_complete(dataset):
    assert validate(dataset) == {}
    manifest = read_manifest(dataset)
    entries = manifest["episodes"]
    assert [e["task"] for e in entries] == list(TASK_NAMES)
    assert [e["seed"] for e in entries] == [DEMO.first(t) for t in TASK_NAMES]
    assert all(e["split"] == "train" and e["length"] == C.EPISODE_STEPS for e in entries)
    assert manifest["action_names"] == list(C.ACTION_NAMES)
    with h5py.File(dataset / entries[0]["file"], "r") as f:
        assert f["observations/images/top"].shape == (C.EPISODE_STEPS, 48, 48, 3)
        assert f["observations/images/side"].shape == (C.EPISODE_STEPS, 48, 64, 3)
        assert f["observations/images/hand"].dtype == np.uint8
        assert f["action"].shape == (C.EPISODE_STEPS, 5) and f["action"].dtype == np.float32
        assert bool(f.attrs["success"]) is True
        assert f["observations/images/top"][10].std() > 5  # real pictures, not zeros
    assert not list(dataset.rglob("*.tmp"))


def _truncate(path: Path) -> None:
    with open(path, "r+b") as f:
        f.truncate(path.stat().st_size // 2)


def _flip_byte(path: Path) -> None:
    with open(path, "r+b") as f:
        f.seek(path.stat().st_size // 2)
        b = f.read(1)
        f.seek(-1, 1)
        f.write(bytes([b[0] ^ 0xFF]))


DAMAGE = {
    "truncated": (_truncate, ("truncated", "checksum")),
    "corrupted_byte": (_flip_byte, ("checksum",)),
    "missing": (lambda p: p.unlink(), ("missing",)),
}


@pytest.mark.parametrize("kind", list(DAMAGE))
def test_validate_catches_damage(copy, kind):
    damage, words = DAMAGE[kind]
    victim = _files(copy)[2]
    damage(copy / victim)
    bad = validate(copy)
    assert list(bad) == [victim]
    text = " ".join(bad[victim])
    assert all(w in text for w in words), text


def test_validate_catches_an_extra_file(copy):
    first = _files(copy)[0]
    extra = Path(first).with_name("episode_099999.hdf5").as_posix()
    shutil.copy(copy / first, copy / extra)
    bad = validate(copy)
    assert list(bad) == [extra]
    assert "extra" in bad[extra][0]


def test_validate_catches_a_manifest_mismatch(copy):
    manifest = json.loads((copy / MANIFEST).read_text())
    manifest["episodes"][1]["seed"] += 1
    (copy / MANIFEST).write_text(json.dumps(manifest))
    bad = validate(copy)
    assert list(bad) == [manifest["episodes"][1]["file"]]
    assert "seed" in " ".join(bad[manifest["episodes"][1]["file"]])


def test_validate_without_manifest_says_so(tmp_path):
    with pytest.raises(FileNotFoundError, match="manifest.json"):
        validate(tmp_path)


def test_interrupted_generation_resumes_to_a_valid_dataset(dataset, copy):
    files = _files(copy)
    (copy / files[0]).unlink()
    _truncate(copy / files[1])
    stray = copy / Path(files[3]).parent / ".episode_x.tmp"
    stray.write_bytes(b"half an episode")
    (copy / f".{MANIFEST}.abc123.tmp").write_text("{")
    generate(copy, per_task=1, val_per_task=0, workers=1, progress=False)
    assert validate(copy) == {}
    assert [p.relative_to(copy).as_posix() for p in copy.rglob("*.tmp")] == []
    # the regenerated episodes are the same bytes as the originals (pure function of task, seed)
    assert read_manifest(copy)["episodes"] == read_manifest(dataset)["episodes"]


def test_mgu_validate_exit_codes(dataset, copy, capsys):
    from benchmarks.cli.main import main

    assert main(["validate", "--data", str(dataset)]) == 0
    _flip_byte(copy / _files(copy)[4])
    assert main(["validate", "--data", str(copy)]) != 0
    out = capsys.readouterr().out
    assert "BAD " + _files(copy)[4] in out
    assert main(["validate", "--data", str(copy / "nowhere")]) != 0
