"""`mgu convert --to lerobot`: every value survives the trip (read back with pyarrow alone), the
metadata is LeRobot v3.0's, a dataset that fails `mgu validate` is refused with its problems,
and a killed or failed conversion leaves nothing that looks like a dataset."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from kitchen_sim import constants as C
from kitchen_sim.lerobot import convert
from kitchen_sim.lerobot import layout as L
from kitchen_sim.lerobot.conversion import PARTIAL
from kitchen_sim.tasks import TASKS
from tests.kitchen_sim.lerobot_data import EPISODES, write_small_dataset

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """Five episodes of two tasks (read-only: copy to damage)."""
    return write_small_dataset(tmp_path_factory.mktemp("episodes") / "data")


@pytest.fixture(scope="module")
def converted(dataset, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("lerobot") / "kitchen"
    convert(dataset, out, progress=False)
    return out


def _source(dataset: Path, file: str) -> dict:
    with h5py.File(dataset / file, "r") as f:
        return {"action": f["action"][()], "state": f["observations/qpos"][()], "task": str(f.attrs["task"]),
                **{cam: f[f"observations/images/{cam}"][()] for cam in C.CAMERAS}}


def _png(data: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)))


def test_round_trip_of_every_value(dataset, converted):
    frames = pq.read_table(converted / L.data_file()).to_pylist()
    episodes = pq.read_table(converted / L.EPISODES_PATH).to_pylist()
    assert len(frames) == sum(steps for *_, steps in EPISODES)
    assert [e["split"] for e in episodes] == ["train"] * 3 + ["val"] * 2  # train first, then val
    for ep in episodes:
        src = _source(dataset, ep["source_file"])
        rows = frames[ep["dataset_from_index"]:ep["dataset_to_index"]]
        assert len(rows) == ep["length"] == len(src["action"])
        np.testing.assert_array_equal(np.array([r["action"] for r in rows], np.float32), src["action"])
        np.testing.assert_array_equal(np.array([r["observation.state"] for r in rows], np.float32), src["state"])
        for cam in C.CAMERAS:
            got = np.stack([_png(r[L.image_key(cam)]["bytes"]) for r in rows])
            assert got.dtype == np.uint8
            np.testing.assert_array_equal(got, src[cam])
        for t, r in enumerate(rows):
            assert (r["frame_index"], r["episode_index"], r["index"]) == (t, ep["episode_index"], ep["dataset_from_index"] + t)
            assert r["timestamp"] == pytest.approx(t / 10, abs=1e-6)
            assert r["task_index"] == C.TASK_NAMES.index(src["task"])
        assert ep["tasks"] == [TASKS[src["task"]].prompt]


def test_info_and_tasks_are_lerobot_v3(converted):
    info = json.loads((converted / L.INFO_PATH).read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 10 and info["robot_type"] == "wx250s"
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (5, 25, len(C.TASK_NAMES))
    assert info["splits"] == {"train": "0:3", "val": "3:5"}
    assert info["data_path"].format(chunk_index=0, file_index=0) == "data/chunk-000/file-000.parquet"
    assert info["video_path"] is None
    feats = info["features"]
    assert feats["action"] == {"dtype": "float32", "shape": [5], "names": list(C.ACTION_NAMES)}
    assert feats["observation.state"]["names"] == list(C.ACTION_NAMES)
    assert feats["observation.images.side"] == {"dtype": "image", "shape": [48, 64, 3],
                                                "names": ["height", "width", "channels"]}
    assert list(feats)[-5:] == ["timestamp", "frame_index", "episode_index", "index", "task_index"]
    assert set(pq.read_schema(converted / L.data_file()).names) == set(feats)
    tasks = pq.read_table(converted / L.TASKS_PATH)
    assert tasks.column("task_index").to_pylist() == list(range(5))
    assert tasks.column("__index_level_0__").to_pylist() == [TASKS[t].prompt for t in C.TASK_NAMES]
    pandas_meta = json.loads(tasks.schema.metadata[b"pandas"])
    assert pandas_meta["index_columns"] == ["__index_level_0__"]  # pandas (so LeRobot) reads prompts as the index


def test_every_task_has_its_own_prompt():
    prompts = L.task_prompts(list(C.TASK_NAMES))
    assert len(set(prompts)) == len(C.TASK_NAMES) and all(p and p == p.strip() for p in prompts)
    with pytest.raises(ValueError, match="does not define"):
        L.task_prompts(["lid_opening", "juggling"])


def test_stats_are_exact(dataset, converted):
    stats = json.loads((converted / L.STATS_PATH).read_text())
    sources = [_source(dataset, f"{task}/episode_{seed:06d}.hdf5") for task, seed, *_ in EPISODES]
    action = np.concatenate([s["action"] for s in sources]).astype(np.float64)
    a = stats["action"]
    np.testing.assert_allclose(a["mean"], action.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(a["std"], action.std(axis=0), rtol=1e-12)
    np.testing.assert_allclose(a["q90"], np.quantile(action, 0.9, axis=0, method="inverted_cdf"))
    assert a["min"] == action.min(axis=0).tolist() and a["count"] == [25]
    top = np.concatenate([s["top"] for s in sources]).reshape(-1, 3) / 255.0
    t = stats["observation.images.top"]
    assert np.array(t["mean"]).shape == (3, 1, 1) and t["count"] == [25]
    np.testing.assert_allclose(np.array(t["mean"])[:, 0, 0], top.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(np.array(t["std"])[:, 0, 0], top.std(axis=0), rtol=1e-9)
    for q in ("q01", "q50", "q99"):
        want = np.quantile(top, float(q[1:]) / 100, axis=0, method="inverted_cdf")
        np.testing.assert_allclose(np.array(t[q])[:, 0, 0], want)
    assert stats["episode_index"]["max"] == [4] and stats["timestamp"]["max"] == pytest.approx([0.6])


def test_image_stats_from_histograms_match_numpy():
    from kitchen_sim.lerobot.stats import channel_histogram, image_stats

    rng = np.random.default_rng(3)
    frames = np.stack([rng.permutation(np.arange(0, 250, 25, dtype=np.uint8)) for _ in range(3)], axis=-1)[None]
    got, pixels = image_stats(channel_histogram(frames), frames=1), frames.reshape(-1, 3) / 255.0  # 10 distinct values
    for q in ("q01", "q10", "q50", "q90", "q99"):
        want = np.quantile(pixels, float(q[1:]) / 100, axis=0, method="inverted_cdf")
        np.testing.assert_allclose(np.array(got[q])[:, 0, 0], want, err_msg=q)
    np.testing.assert_allclose(np.array(got["max"])[:, 0, 0], 225 / 255)
    assert got["count"] == [1]


def test_episode_rows_carry_their_own_stats(converted):
    ep = pq.read_table(converted / L.EPISODES_PATH).to_pylist()[1]
    frames = pq.read_table(converted / L.data_file()).to_pylist()[ep["dataset_from_index"]:ep["dataset_to_index"]]
    state = np.array([r["observation.state"] for r in frames], np.float64)
    np.testing.assert_allclose(ep["stats/observation.state/max"], state.max(axis=0))
    assert ep["stats/observation.images.hand/count"] == [ep["length"]]


def _damage(dataset: Path, tmp_path: Path) -> Path:
    bad = tmp_path / "bad"
    shutil.copytree(dataset, bad)
    victim = bad / "lid_opening/episode_000003.hdf5"
    with open(victim, "r+b") as f:
        f.truncate(victim.stat().st_size // 2)
    return bad


def test_a_dataset_that_fails_validate_is_refused(dataset, tmp_path):
    bad, out = _damage(dataset, tmp_path), tmp_path / "out"
    with pytest.raises(ValueError) as err:
        convert(bad, out, progress=False)
    message = str(err.value)
    assert "fails `mgu validate`" in message
    assert "lid_opening/episode_000003.hdf5: checksum differs from the manifest" in message
    assert "demos_config.json" in message  # the fix
    assert not out.exists() and not list(tmp_path.glob(f"*{PARTIAL}"))


def test_an_existing_output_is_refused(converted, dataset, tmp_path):
    with pytest.raises(ValueError, match="already exists and is a LeRobot dataset"):
        convert(dataset, converted, progress=False)
    empty = tmp_path / "empty"
    empty.mkdir()
    assert convert(dataset, empty, progress=False)["frames"] == 25  # an empty folder is taken


KILL_AT_THIRD_EPISODE = """
import os, signal, sys
from pathlib import Path
import kitchen_sim.lerobot.conversion as c
read, seen = c.read_episode, []
def read_then_die(*args):
    seen.append(1)
    if len(seen) == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    return read(*args)
c.read_episode = read_then_die
c.convert(Path(sys.argv[1]), Path(sys.argv[2]), progress=False)
"""


def test_a_killed_conversion_leaves_no_dataset(dataset, tmp_path):
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-c", KILL_AT_THIRD_EPISODE, str(dataset), str(out)], timeout=120)
    assert run.returncode == -9  # SIGKILL, mid-way
    assert not out.exists()
    (partial,) = tmp_path.glob(f".out.*{PARTIAL}")
    assert (partial / L.data_file()).exists()  # it had started writing frames ...
    assert not (partial / L.INFO_PATH).exists()  # ... but nothing there reads as a finished dataset
    assert convert(dataset, out, progress=False)["episodes"] == 5  # and a new run completes


def test_a_failed_conversion_cleans_up(dataset, tmp_path, monkeypatch):
    import kitchen_sim.lerobot.conversion as module

    def broken(path, cameras):
        raise OSError(f"disk full while reading {path}")

    monkeypatch.setattr(module, "read_episode", broken)
    with pytest.raises(OSError, match="disk full"):
        convert(dataset, tmp_path / "out", progress=False)
    assert list(tmp_path.iterdir()) == []


def test_video_option_writes_one_mp4_per_camera(dataset, tmp_path):
    pytest.importorskip("av")
    from kitchen_sim.lerobot.video import decode

    out = tmp_path / "video"
    convert(dataset, out, video=True, progress=False)
    info = json.loads((out / L.INFO_PATH).read_text())
    assert info["video_path"] == L.VIDEO_PATH
    top = info["features"]["observation.images.top"]
    assert top["dtype"] == "video" and top["info"]["video.codec"] == "av1" and top["info"]["video.fps"] == 10
    assert not any("images" in name for name in pq.read_schema(out / L.data_file()).names)
    episodes = pq.read_table(out / L.EPISODES_PATH).to_pylist()
    decoded = decode(out / L.video_file("observation.images.top"))
    assert len(decoded) == 25
    for ep in episodes:
        start = round(ep["videos/observation.images.top/from_timestamp"] * 10)
        assert start == ep["dataset_from_index"]
        assert ep["videos/observation.images.top/to_timestamp"] == pytest.approx(ep["dataset_to_index"] / 10)
        src = _source(dataset, ep["source_file"])["top"]
        error = np.abs(decoded[start:start + ep["length"]].astype(int) - src).mean()
        assert error < 12, f"episode {ep['episode_index']}: mean error {error:.1f} of 255"  # lossy, not garbage
