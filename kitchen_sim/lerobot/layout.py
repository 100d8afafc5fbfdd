"""The LeRobotDataset v3.0 layout that `mgu convert` writes: paths, features, info.json, tasks."""

from __future__ import annotations

import json
from pathlib import Path

CODEBASE_VERSION = "v3.0"  # what lerobot >= 0.4 reads
ROBOT_TYPE = "wx250s"  # Trossen WidowX-250 6DOF
CHUNKS_SIZE, DATA_FILES_SIZE_IN_MB, VIDEO_FILES_SIZE_IN_MB = 1000, 100, 200  # LeRobot's defaults, for appending

INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"

ACTION = "action"
STATE = "observation.state"  # /observations/qpos: the measured joints, named as the action's
IMAGE_NAMES = ["height", "width", "channels"]
# every frame's bookkeeping columns, after the data columns (LeRobot's DEFAULT_FEATURES)
INDEX_FEATURES = {"timestamp": "float32", "frame_index": "int64", "episode_index": "int64",
                  "index": "int64", "task_index": "int64"}


def image_key(camera: str) -> str:
    """`top` -> `observation.images.top`."""
    return f"observation.images.{camera}"


def data_file(chunk: int = 0, file: int = 0) -> str:
    return DATA_PATH.format(chunk_index=chunk, file_index=file)


def video_file(key: str, chunk: int = 0, file: int = 0) -> str:
    return VIDEO_PATH.format(video_key=key, chunk_index=chunk, file_index=file)


def features(manifest: dict, videos: dict[str, dict] | None = None) -> dict[str, dict]:
    """The `features` of info.json for a dataset with this manifest.

    Args:
        manifest: the episode files' manifest.json (cameras and action names).
        videos: camera -> the `info` of its mp4 (`--video`); None stores every image losslessly
            as an `image` feature (PNG inside the data parquet).
    """
    names = list(manifest["action_names"])
    out = {ACTION: {"dtype": "float32", "shape": [len(names)], "names": names},
           STATE: {"dtype": "float32", "shape": [len(names)], "names": names}}
    for cam, spec in manifest["cameras"].items():
        out[image_key(cam)] = {"dtype": "video" if videos else "image",
                               "shape": [int(spec["height"]), int(spec["width"]), 3], "names": IMAGE_NAMES}
        if videos:
            out[image_key(cam)]["info"] = videos[cam]
    out.update({key: {"dtype": dtype, "shape": [1], "names": None} for key, dtype in INDEX_FEATURES.items()})
    return out


def splits(n_train: int, n_val: int) -> dict[str, str]:
    """Episode ranges "start:stop" of each split: train episodes come first, then val."""
    out = {"train": f"0:{n_train}"}
    if n_val:
        out["val"] = f"{n_train}:{n_train + n_val}"
    return out


def info(feats: dict, *, episodes: int, frames: int, tasks: int, fps: int, split: dict, video: bool) -> dict:
    """The whole of meta/info.json."""
    return {"codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE, "total_episodes": episodes,
            "total_frames": frames, "total_tasks": tasks, "chunks_size": CHUNKS_SIZE,
            "data_files_size_in_mb": DATA_FILES_SIZE_IN_MB, "video_files_size_in_mb": VIDEO_FILES_SIZE_IN_MB,
            "fps": fps, "splits": split, "data_path": DATA_PATH, "video_path": VIDEO_PATH if video else None,
            "features": feats}


def task_prompts(task_names: list[str]) -> list[str]:
    """Each task's natural-language prompt (the task classes' `prompt`), in task-index order.

    Raises:
        ValueError: a task this project does not define.
    """
    from kitchen_sim.tasks import TASKS

    unknown = [t for t in task_names if t not in TASKS]
    if unknown:
        raise ValueError(f"the dataset names task(s) {unknown} that this project does not define "
                         f"(known: {', '.join(TASKS)}); convert it with the version that recorded it")
    return [TASKS[t].prompt for t in task_names]


def hf_features(feats: dict) -> dict:
    """The `datasets` library's description of the data parquet's columns (its schema metadata)."""
    out = {}
    for key, ft in feats.items():
        if ft["dtype"] == "video":
            continue  # in the mp4s, not in the parquet
        if ft["dtype"] == "image":
            out[key] = {"_type": "Image"}
        elif ft["shape"] == [1]:
            out[key] = {"dtype": ft["dtype"], "_type": "Value"}
        else:
            out[key] = {"feature": {"dtype": ft["dtype"], "_type": "Value"}, "length": ft["shape"][0], "_type": "List"}
    return {b"huggingface": json.dumps({"info": {"features": out}}).encode()}


def write_tasks(path: Path, prompts: list[str]) -> None:
    """meta/tasks.parquet: the prompts as the index of a `task_index` column, as pandas writes it."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    index = "__index_level_0__"
    pandas_meta = {"index_columns": [index],
                   "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode",
                                       "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
                   "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                                "numpy_type": "int64", "metadata": None},
                               {"name": None, "field_name": index, "pandas_type": "unicode",
                                "numpy_type": "object", "metadata": None}],
                   "creator": {"library": "pyarrow", "version": pa.__version__}}
    table = pa.table({"task_index": pa.array(range(len(prompts)), pa.int64()), index: pa.array(prompts, pa.string())})
    pq.write_table(table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()}), path)
