"""The files of one LeRobotDataset v3.0, written episode by episode into a folder."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from kitchen_sim.lerobot import layout as L
from kitchen_sim.lerobot.stats import channel_histogram, image_stats, vector_stats


def pyarrow_modules():
    """pyarrow and pyarrow.parquet, or a ValueError saying how to install them."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:
        raise ValueError("`mgu convert` needs pyarrow, which is not installed; install the extra with "
                         "`pip install -e '.[lerobot]'`") from exc
    return pa, pq


def png(frame: np.ndarray) -> bytes:
    """A uint8 (H, W, 3) image as PNG (lossless)."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(frame).save(buf, format="PNG")
    return buf.getvalue()


def fps_of(period: float, where: Path) -> int:
    """Frames per second of a control period, which LeRobot needs whole."""
    fps = round(1.0 / period)
    if fps < 1 or abs(fps * period - 1.0) > 1e-6:
        raise ValueError(f"{where}: control period {period} s is not 1/N s; LeRobot needs a whole number of "
                         "frames per second")
    return fps


class DatasetWriter:
    """`add` each episode in episode order, then `finish`: data parquet, mp4s and meta/ under `root`.

    Args:
        manifest: the source dataset's manifest (cameras, action and task names).
        video: one mp4 per camera instead of PNG `image` columns.
    """

    def __init__(self, root: Path, manifest: dict, video: bool):
        self.root, self.manifest, self.video = root, manifest, video
        self.cameras, self.tasks = list(manifest["cameras"]), list(manifest["task_names"])
        self.prompts = L.task_prompts(self.tasks)
        self.pa, self.pq = pyarrow_modules()
        self.values = {name: [] for name in (L.ACTION, L.STATE, *L.INDEX_FEATURES)}  # for the global stats
        self.histograms = {cam: np.zeros((3, 256), np.int64) for cam in self.cameras}
        self.rows: list[dict] = []
        self.fps: int | None = None
        self.frames = 0
        self._parquet = None
        self._videos: dict = {}
        placeholder = {cam: {} for cam in self.cameras} if video else None  # video info: read back at the end
        self._schema_metadata = L.hf_features(L.features(manifest, placeholder))

    def add(self, entry: dict, ep: dict) -> None:
        """One episode: its manifest `entry` and the arrays of `conversion.read_episode`."""
        path = Path(entry["file"])
        fps = fps_of(ep["period"], path)
        if self.fps is not None and fps != self.fps:
            raise ValueError(f"{path}: control period {ep['period']} s differs from the first episode's 1/{self.fps} s")
        self.fps = fps
        index = len(self.rows)
        steps, first = len(ep["action"]), self.frames
        values = {L.ACTION: ep["action"], L.STATE: ep["state"], **self._index_columns(ep, index, first)}
        stats = {name: vector_stats(v) for name, v in values.items()}
        columns = {L.ACTION: self._column(ep["action"]), L.STATE: self._column(ep["state"])}  # features' order
        row = {"episode_index": index, "tasks": [self.prompts[values["task_index"][0]]], "length": steps,
               "data/chunk_index": 0, "data/file_index": 0, "dataset_from_index": first, "dataset_to_index": first + steps}
        for cam in self.cameras:
            key, frames, hist = L.image_key(cam), ep["images"][cam], channel_histogram(ep["images"][cam])
            self.histograms[cam] += hist
            stats[key] = image_stats(hist, steps)
            if self.video:
                self._camera_video(cam, frames).add(frames)
                row.update({f"videos/{key}/chunk_index": 0, f"videos/{key}/file_index": 0,
                            f"videos/{key}/from_timestamp": first / fps, f"videos/{key}/to_timestamp": (first + steps) / fps})
            else:
                columns[key] = self._images(frames)
        columns.update({name: self._column(values[name]) for name in L.INDEX_FEATURES})
        for name, v in values.items():
            self.values[name].append(v)
        row.update({f"stats/{k}/{s}": v for k, st in stats.items() for s, v in st.items()})
        row.update({"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0, "source_file": entry["file"],
                    "source_seed": int(entry["seed"]), "split": entry.get("split", "train")})
        self.rows.append(row)
        self._write_frames(columns)
        self.frames += steps

    def finish(self) -> None:
        """Close the data and video files, then write meta/ (info.json last)."""
        from kitchen_sim.lerobot.video import video_info

        self._parquet.close()
        for v in self._videos.values():
            v.close()
        feats = L.features(self.manifest, {cam: video_info(v.path) for cam, v in self._videos.items()} or None)
        stats = {name: vector_stats(np.concatenate(v)) for name, v in self.values.items()}
        stats.update({L.image_key(cam): image_stats(h, self.frames) for cam, h in self.histograms.items()})
        (self.root / L.EPISODES_PATH).parent.mkdir(parents=True)
        self.pq.write_table(self.pa.Table.from_pylist(self.rows), self.root / L.EPISODES_PATH)
        L.write_tasks(self.root / L.TASKS_PATH, self.prompts)
        (self.root / L.STATS_PATH).write_text(json.dumps(stats, indent=1))
        n_val = sum(r["split"] == "val" for r in self.rows)
        body = L.info(feats, episodes=len(self.rows), frames=self.frames, tasks=len(self.prompts), fps=self.fps,
                      split=L.splits(len(self.rows) - n_val, n_val), video=self.video)
        (self.root / L.INFO_PATH).write_text(json.dumps(body, indent=4))

    def _index_columns(self, ep: dict, index: int, first: int) -> dict[str, np.ndarray]:
        """timestamp, frame_index, episode_index, index and task_index of every frame."""
        steps = len(ep["action"])
        frame = np.arange(steps, dtype=np.int64)
        return {"timestamp": (frame / self.fps).astype(np.float32), "frame_index": frame,
                "episode_index": np.full(steps, index, np.int64), "index": first + frame,
                "task_index": np.full(steps, self.tasks.index(ep["task"]), np.int64)}

    def _column(self, values: np.ndarray):
        """(T,) -> a plain column; (T, D) float32 -> a fixed-size list (`datasets`' List(length=D))."""
        if values.ndim == 1:
            return self.pa.array(values)
        flat = self.pa.array(values.reshape(-1).astype(np.float32), self.pa.float32())
        return self.pa.FixedSizeListArray.from_arrays(flat, values.shape[1])

    def _images(self, frames: np.ndarray):
        """A `datasets` Image column: {bytes: PNG, path: a name} per frame."""
        pa = self.pa
        return pa.StructArray.from_arrays([pa.array([png(x) for x in frames], pa.binary()),
                                           pa.array([f"frame-{t:06d}.png" for t in range(len(frames))], pa.string())],
                                          names=["bytes", "path"])

    def _camera_video(self, cam: str, frames: np.ndarray):
        from kitchen_sim.lerobot.video import CameraVideo

        if cam not in self._videos:
            height, width = frames.shape[1:3]
            self._videos[cam] = CameraVideo(self.root / L.video_file(L.image_key(cam)), self.fps, height, width)
        return self._videos[cam]

    def _write_frames(self, columns: dict) -> None:
        table = self.pa.table(columns).replace_schema_metadata(self._schema_metadata)
        if self._parquet is None:
            path = self.root / L.data_file()
            path.parent.mkdir(parents=True)
            self._parquet = self.pq.ParquetWriter(path, table.schema)
        self._parquet.write_table(table)
