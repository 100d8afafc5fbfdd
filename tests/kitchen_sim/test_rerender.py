"""Re-rendering a dataset: all factors off reproduces it, copies are seeded, valid and atomic."""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim import rerender as rr
from kitchen_sim.dataset import read_manifest
from kitchen_sim.generate import generate
from kitchen_sim.validation import validate
from kitchen_sim.visual import VisualPerturbation, VisualRanges
from kitchen_sim.visual.props import free_groups

RANGES = VisualRanges(camera_deg=3, camera_cm=1, light=0.3, colours=0.2, distractors=2)
UNCHANGED = ("action", "observations/qpos", "sim/qpos", "sim/qvel", "sim/time")


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    """Three expert episodes of two tasks (one of them validation)."""
    root = tmp_path_factory.mktemp("rerender") / "data"
    generate(root, per_task=2, val_per_task=1, tasks=["lid_opening", "ball_transport"], workers=1, progress=False)
    (root / "lid_opening" / "episode_000001.hdf5").unlink()  # two tasks, three episodes: quicker
    manifest = json.loads((root / "manifest.json").read_text())
    manifest["episodes"] = [e for e in manifest["episodes"] if e["file"] != "lid_opening/episode_000001.hdf5"]
    (root / "manifest.json").write_text(json.dumps(manifest))
    return root


def _read(path):
    with h5py.File(path, "r") as f:
        return ({cam: f[f"observations/images/{cam}"][()] for cam in C.CAMERAS}, {k: f[k][()] for k in UNCHANGED},
                dict(f.attrs))


def test_every_factor_off_reproduces_the_stored_images_and_leaves_actions_untouched(source, tmp_path):
    summary = rr.rerender(source, tmp_path / "same", VisualRanges(), workers=1, progress=False)
    assert summary["episodes"] == 3 and summary["rendered"] == 3
    for entry in read_manifest(tmp_path / "same")["episodes"]:
        images, arrays, attrs = _read(tmp_path / "same" / entry["file"])
        src_images, src_arrays, src_attrs = _read(source / entry["source_file"])
        for cam in C.CAMERAS:
            assert np.abs(images[cam].astype(int) - src_images[cam]).max() <= 1, cam
        for key in UNCHANGED:
            assert np.array_equal(arrays[key], src_arrays[key]), key
        assert {k: v for k, v in attrs.items() if k != "rerender"}.keys() == src_attrs.keys()
        assert VisualPerturbation.from_json(json.loads(attrs["rerender"])["perturbation"]).nominal


def test_copies_are_a_valid_dataset_recording_their_draw(source, tmp_path):
    out = tmp_path / "copies"
    rr.rerender(source, out, RANGES, copies=2, seed=5, keep_source=True, workers=2, progress=False)
    assert validate(out) == {}
    manifest = read_manifest(out)
    assert manifest["rerender"]["ranges"] == RANGES.to_json() and manifest["rerender"]["seed"] == 5
    entries = manifest["episodes"]
    assert len(entries) == 3 * 3 and sorted({e["copy"] for e in entries}) == [0, 1, 2]
    source_entries = {e["file"]: e for e in read_manifest(source)["episodes"]}
    for e in entries:
        original = source_entries[e["source_file"]]
        assert (e["task"], e["seed"], e["split"]) == (original["task"], original["seed"], original["split"])
        images, arrays, attrs = _read(out / e["file"])
        src_images, src_arrays, _ = _read(source / e["source_file"])
        for key in UNCHANGED:
            assert np.array_equal(arrays[key], src_arrays[key]), key
        if e["copy"] == 0:
            assert e["file"] == e["source_file"] and e["sha256"] == original["sha256"]
            continue
        record = json.loads(attrs["rerender"])
        assert (record["seed"], record["copy"], record["source_file"]) == (5, e["copy"], e["source_file"])
        drawn = VisualPerturbation.from_json(record["perturbation"])
        assert drawn == RANGES.sample(rr.copy_key(5, e["task"], e["seed"], e["copy"]))
        assert all(np.abs(images[c].astype(int) - src_images[c]).mean() > 2 for c in C.CAMERAS)


def test_the_same_seed_gives_the_same_copies_and_another_seed_others(source, tmp_path):
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        rr.rerender(source, tmp_path / name, RANGES, seed=seed, workers=1, progress=False)
    file = read_manifest(tmp_path / "a")["episodes"][0]["file"]
    (a, _, attrs_a), (b, _, attrs_b), (c, _, _) = (_read(tmp_path / n / file) for n in "abc")
    assert attrs_a["rerender"] == attrs_b["rerender"]
    assert all(np.array_equal(a[cam], b[cam]) for cam in C.CAMERAS)
    assert not all(np.array_equal(a[cam], c[cam]) for cam in C.CAMERAS)


def test_a_killed_run_leaves_no_dataset_and_the_same_command_resumes(source, tmp_path, monkeypatch):
    out, real = tmp_path / "out", rr._render_copy
    done = []

    def dies_after_two(job, views):
        if len(done) == 2:
            raise KeyboardInterrupt
        done.append(job["file"])
        return real(job, views)

    monkeypatch.setattr(rr, "_render_copy", dies_after_two)
    with pytest.raises(KeyboardInterrupt):
        rr.rerender(source, out, RANGES, copies=2, workers=1, progress=False)
    assert not out.exists()
    assert not (out.with_name("out.partial") / "manifest.json").exists()
    with pytest.raises(FileNotFoundError):
        validate(out)
    monkeypatch.setattr(rr, "_render_copy", real)
    summary = rr.rerender(source, out, RANGES, copies=2, workers=1, progress=False)
    assert (summary["kept"], summary["rendered"]) == (2, 4)
    assert validate(out) == {} and not out.with_name("out.partial").exists()
    again = rr.rerender(source, out, RANGES, copies=2, workers=1, progress=False)
    assert again["already_done"] and again["rendered"] == 0


def test_bad_input_is_refused_with_the_fix(source, tmp_path):
    with pytest.raises(FileNotFoundError, match="is not a dataset"):
        rr.rerender(tmp_path / "nothing", tmp_path / "x", RANGES)
    with pytest.raises(ValueError, match="inside it"):
        rr.rerender(source, source / "copies", RANGES)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="already holds files"):
        rr.rerender(source, tmp_path / "full", RANGES)
    with pytest.raises(ValueError, match="copies must be 1 or more"):
        rr.rerender(source, tmp_path / "y", RANGES, copies=0)
    broken = tmp_path / "broken"
    shutil.copytree(source, broken)
    victim = broken / read_manifest(broken)["episodes"][0]["file"]
    victim.write_bytes(victim.read_bytes()[:1000])
    with pytest.raises(ValueError, match=f"1 unsound episode file.*mgu validate {broken}"):
        rr.rerender(broken, tmp_path / "z", RANGES)
    assert not (tmp_path / "z").exists() and not (tmp_path / "z.partial").exists()


def test_props_copies_move_the_tasks_free_props_only_and_record_them(source, tmp_path):
    out = tmp_path / "props"
    rr.rerender(source, out, VisualRanges(props_cm=2.5), copies=1, seed=0, workers=1, progress=False)
    assert validate(out) == {}
    for entry in read_manifest(out)["episodes"]:
        images, arrays, attrs = _read(out / entry["file"])
        src_images, src_arrays, _ = _read(source / entry["source_file"])
        moved = VisualPerturbation.from_json(json.loads(attrs["rerender"])["perturbation"]).props
        assert set(moved) == {b for g in free_groups(entry["task"]) for b in g}
        assert np.abs(images["top"].astype(int) - src_images["top"]).max() > 1  # the props are drawn elsewhere
        for key in UNCHANGED:
            assert np.array_equal(arrays[key], src_arrays[key]), key  # the actions and states are the episode's
