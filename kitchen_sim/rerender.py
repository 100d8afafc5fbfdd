"""Render the episodes of a dataset again under randomised visual conditions: same actions, new images.

Every episode file stores the simulator state of each step, so its views can be rendered again
without running the expert. Copy k (1..K) of the episode of (task, seed) is drawn by
`VisualRanges.sample([rerender seed, RERENDER_STREAM, task index, seed, k])`: a pure function of
those numbers, recorded in the copy's `rerender` attribute and in the manifest.

The new dataset is written into `OUT.partial/` and renamed to `OUT` once its manifest is written,
so a killed run leaves nothing that looks like a dataset; the same command again resumes it.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import shutil
import signal
from pathlib import Path

import h5py
import numpy as np

from kitchen_sim import constants as C
from kitchen_sim import render
from kitchen_sim.dataset import (
    MANIFEST,
    atomic_write_bytes,
    check_outside,
    copy_episode,
    manifest_recording,
    read_manifest,
    sha256,
    write_manifest,
)
from kitchen_sim.lock import exclusive
from kitchen_sim.progress import progress_bar
from kitchen_sim.protocols import episode_layout
from kitchen_sim.validation import check_episode, validate
from kitchen_sim.visual import ViewRenderer, VisualRanges

RERENDER_STREAM = 17
PARTIAL = ".partial"  # OUT.partial: the dataset while it is being written
PLAN = ".rerender_plan.json"  # in OUT.partial: what it is being written with (for resuming)

_WORKER_VIEWS: ViewRenderer | None = None  # a pool worker process's renderer, made by _init_worker


def copy_file(source_file: str, copy: int) -> str:
    """`lid_opening/episode_000123.hdf5`, 2 -> `lid_opening/episode_000123_copy2.hdf5`."""
    return f"{source_file.removesuffix('.hdf5')}_copy{copy}.hdf5"


def copy_key(seed: int, task: str, episode_seed: int, copy: int) -> list[int]:
    """The seed key of copy `copy` of the episode of (`task`, `episode_seed`)."""
    return [seed, RERENDER_STREAM, C.TASK_NAMES.index(task), episode_seed, copy]


def render_episode(views: ViewRenderer, path: Path) -> dict[str, np.ndarray]:
    """Every step of the episode file `path` rendered again under `views`' perturbation."""
    with h5py.File(path, "r") as f:
        qpos, qvel = f["sim/qpos"][()], f["sim/qvel"][()]
    frames = [views.render(q, v) for q, v in zip(qpos, qvel, strict=True)]
    return {cam: np.stack([f[cam] for f in frames]) for cam in C.CAMERAS}


def _init_worker(image_scale: float = 1.0) -> None:
    global _WORKER_VIEWS
    os.environ.setdefault("LP_NUM_THREADS", "1")
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it terminates the pool
    _WORKER_VIEWS = ViewRenderer(image_scale=image_scale)


def _pool_job(job: dict) -> tuple[str, str]:
    return _render_copy(job, _WORKER_VIEWS)


def _render_copy(job: dict, views: ViewRenderer) -> tuple[str, str]:
    """Write one randomised copy; returns (its file, relative to the dataset, and its sha256)."""
    ranges = VisualRanges(**job["ranges"])
    protocol = job.get("protocol", 1)  # protocol 2's distractors keep clear of the episode's own layout
    layout = episode_layout(protocol, job["episode_seed"]) if protocol != 1 and ranges.distractors else None
    perturbation = ranges.sample(copy_key(job["seed"], job["task"], job["episode_seed"], job["copy"]), layout=layout,
                                 task=job["task"])
    views.apply(perturbation)
    source = Path(job["source"])
    record = {"seed": job["seed"], "copy": job["copy"], "stream": RERENDER_STREAM, "source_file": job["source_file"],
              "source_sha256": job["source_sha256"], "ranges": ranges.to_json(),
              "perturbation": perturbation.to_json(), "gl_backend": render.BACKEND}
    dest = Path(job["dest"])
    copy_episode(source, dest, render_episode(views, source), {"rerender": json.dumps(record)})
    return job["file"], sha256(dest)


def source_fingerprint(manifest: dict) -> str:
    """A short hash of a dataset's episode files and checksums."""
    body = json.dumps(sorted((e["file"], e["sha256"]) for e in manifest["episodes"]))
    return hashlib.sha256(body.encode()).hexdigest()[:16]


def rerender(source: Path, out: Path, ranges: VisualRanges, copies: int = 1, seed: int = 0,
             keep_source: bool = False, workers: int = 2, progress: bool = True) -> dict:
    """Write `copies` randomised copies of every episode of the dataset `source` as the dataset `out`.

    Args:
        ranges: the randomisation factors (all off: the copies reproduce the stored images).
        seed: the rerender seed; the same seed gives the same copies.
        keep_source: also put the source episodes in `out`, unchanged (copy 0).
        workers: processes rendering episodes; below 2, this process renders them.

    Returns:
        The summary: `episodes` (in `out`), `rendered` (now), `kept` (from an interrupted run),
        `out`, and `already_done`: True when `out` was already this very dataset (nothing done now).

    Raises:
        ValueError: `copies` below 1, `source` has unsound files, `out` is `source` or inside it,
            or `out` already holds other files.
        FileNotFoundError: `source` is not a dataset.
        LockedError: another process is writing `out`.
    """
    source, out = Path(source), Path(out)
    if copies < 1:
        raise ValueError(f"copies must be 1 or more, got {copies}")
    manifest = read_manifest(source)
    check_outside(out, source)
    record = {"source": str(source), "source_fingerprint": source_fingerprint(manifest), "seed": seed,
              "copies": copies, "keep_source": keep_source, "stream": RERENDER_STREAM, "ranges": ranges.to_json()}
    bad = validate(source)
    if bad:
        name, problems = sorted(bad.items())[0]
        raise ValueError(f"{source} has {len(bad)} unsound episode file(s) (first: {name}: {problems[0]}); "
                         f"run `mgu validate {source}` and regenerate them with `mgu demos --out {source}`")
    with exclusive(out.with_name(f".{out.name}.lock"), f"mgu rerender --out {out}"):
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            if _same_plan(_finished_record(out), record):
                return {"episodes": len(read_manifest(out)["episodes"]), "rendered": 0, "kept": 0,
                        "out": str(out), "already_done": True}
            raise ValueError(f"{out} already holds files (and not this rerender); give --out a new folder, "
                             f"or delete {out} first")
        partial = out.with_name(out.name + PARTIAL)
        summary = _rerender(source, partial, manifest, record, workers, progress)
        if out.is_dir():
            out.rmdir()  # empty (checked above)
        os.replace(partial, out)
    return {**summary, "out": str(out), "already_done": False}


def _finished_record(out: Path) -> dict | None:
    try:
        return json.loads((out / MANIFEST).read_text()).get("rerender")
    except (OSError, ValueError):
        return None


def _same_plan(a: dict | None, b: dict) -> bool:
    """Whether two rerender records describe the same output (the source's path may differ)."""
    return a is not None and {k: v for k, v in a.items() if k != "source"} == {k: v for k, v in b.items()
                                                                             if k != "source"}


def _start(partial: Path, record: dict) -> None:
    """Make `partial` ready: kept when it holds an interrupted run of this plan, else started afresh."""
    plan = partial / PLAN
    if partial.is_dir():
        ours = plan.is_file() or not any(partial.iterdir())
        if not ours:
            raise ValueError(f"{partial} exists and was not written by `mgu rerender`; move it away")
        try:
            same = _same_plan(json.loads(plan.read_text()), record)
        except (OSError, ValueError):
            same = False
        if not same:
            shutil.rmtree(partial)
    for stray in partial.rglob(".*.tmp") if partial.is_dir() else ():
        stray.unlink(missing_ok=True)  # an interrupted atomic write
    partial.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(plan, lambda tmp: tmp.write_text(json.dumps(record)))


def _rerender(source: Path, partial: Path, manifest: dict, record: dict, workers: int, progress: bool) -> dict:
    _start(partial, record)
    recording = manifest_recording(manifest)  # the copies keep their source's
    image_scale = recording.image_scale
    entries, jobs, digests = [], [], {}
    for entry in manifest["episodes"]:
        copies = [0] if record["keep_source"] else []
        for copy in [*copies, *range(1, record["copies"] + 1)]:
            file = entry["file"] if copy == 0 else copy_file(entry["file"], copy)
            dest = partial / file
            entries.append({**entry, "file": file, "copy": copy, "source_file": entry["file"]})
            if dest.is_file() and not check_episode(dest, image_scale=image_scale):
                digests[file] = sha256(dest)  # done by an interrupted run of the same plan
            elif copy == 0:
                atomic_write_bytes(dest, lambda tmp, src=source / entry["file"]: shutil.copyfile(src, tmp))
                digests[file] = entry["sha256"]
            else:
                jobs.append({"source": str(source / entry["file"]), "source_file": entry["file"],
                             "source_sha256": entry["sha256"], "dest": str(dest), "file": file, "copy": copy,
                             "task": entry["task"], "episode_seed": entry["seed"], "seed": record["seed"],
                             "ranges": record["ranges"], "protocol": recording.protocol})
    kept = sum(1 for e in entries if e["copy"] > 0) - len(jobs)
    bar = progress_bar(len(jobs) + kept, "rerender", unit="ep", initial=kept, disable=not progress)
    pool = (mp.get_context("spawn").Pool(workers, initializer=_init_worker, initargs=(image_scale,))
            if workers > 1 and len(jobs) > 1 else None)
    views = None if pool else ViewRenderer(image_scale=image_scale)
    try:
        results = pool.imap_unordered(_pool_job, jobs) if pool else (_render_copy(job, views) for job in jobs)
        for file, digest in results:
            digests[file] = digest
            bar.update(1)
    except BaseException:  # Ctrl-C or an error: stop the workers now
        if pool:
            pool.terminate()
            pool.join()
            pool = None
        raise
    finally:
        bar.close()
        if views:
            views.close()
        if pool:
            pool.close()
            pool.join()
    entries = [{**e, "sha256": digests[e["file"]]} for e in entries]
    write_manifest(partial, entries, recording, extra={"rerender": record})
    (partial / PLAN).unlink()
    return {"episodes": len(entries), "rendered": len(jobs), "kept": kept}
