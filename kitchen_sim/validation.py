"""Is a dataset sound? Every episode file checked against its manifest, and the one-line refusal
that commands give for a dataset that is not."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.dataset import MANIFEST, SCHEMA_VERSION, manifest_recording, read_manifest, sha256
from kitchen_sim.image_scale import camera_shapes


def validation_refusal(data: Path, bad: dict[str, list[str]], what: str) -> str:
    """Why a dataset that fails `mgu validate` is not `what` ("converted", "trained"), in its words."""
    lines = [f"{name}: {p}" for name, problems in sorted(bad.items()) for p in problems]
    more = f" (and {len(lines) - 5} more)" if len(lines) > 5 else ""
    return (f"{data} fails `mgu validate` ({len(bad)} bad file(s)): " + "; ".join(lines[:5]) + more +
            f"; nothing was {what}: rerun the `mgu demos` command that made it (its arguments are in "
            f"{Path(data) / 'demos_config.json'}) to rewrite those episodes, then try again")


def check_episode(path: Path, expected: dict | None = None, image_scale: float | None = None,
                  shapes: dict[str, tuple[int, int]] | None = None) -> list[str]:
    """Problems with one episode file (empty when it is sound; `["missing"]` when it is absent).

    Checks the images (uint8, the camera's shape, the last chunk readable), the action and joint
    state (float32, 5 wide) and the sim datasets, each as long as the first camera's images; the
    schema version; and that the actions are finite.

    Args:
        expected: the file's manifest entry, when known: its `sha256`, `task`, `seed` and
            `length` (those it has) must then match the file.
        image_scale: the image size the file must have (its dataset's); None takes the one the
            file says it was recorded at (its `image_scale` attribute, 1 where absent).
        shapes: each camera's (height, width) the file must have, when its dataset declares them
            (its manifest's `cameras`); they take the place of the sizes at `image_scale`.
    """
    problems: list[str] = []
    if not path.exists():
        return ["missing"]
    if expected and "sha256" in expected and sha256(path) != expected["sha256"]:
        problems.append("checksum differs from the manifest (corrupted or modified)")
    try:
        with h5py.File(path, "r") as f:
            if shapes is None:
                shapes = camera_shapes(f.attrs.get("image_scale", 1.0) if image_scale is None else image_scale)
            length = None
            for cam in C.CAMERAS:
                key = f"observations/images/{cam}"
                if key not in f:
                    problems.append(f"no dataset {key}")
                    continue
                d = f[key]
                h, w = shapes[cam]
                if d.dtype != np.uint8 or d.shape[1:] != (h, w, 3):
                    problems.append(f"{key} is {d.dtype} {d.shape}, expected uint8 (T, {h}, {w}, 3)")
                length = d.shape[0] if length is None else length
                d[-1]  # reads the last chunk: catches truncation
            for key, width in (("action", 5), ("observations/qpos", 5)):
                if key not in f:
                    problems.append(f"no dataset {key}")
                elif f[key].shape != (length, width) or f[key].dtype != np.float32:
                    problems.append(f"{key} is {f[key].dtype} {f[key].shape}, expected float32 ({length}, {width})")
            for key in ("sim/qpos", "sim/qvel", "sim/time"):
                if key not in f or f[key].shape[0] != length:
                    problems.append(f"{key} missing or not of length {length}")
            if f.attrs.get("schema_version") != SCHEMA_VERSION:
                problems.append(f"schema_version {f.attrs.get('schema_version')} != {SCHEMA_VERSION}")
            if expected:
                for key in ("task", "seed"):
                    if key in expected and f.attrs.get(key) != expected[key]:
                        problems.append(f"attribute {key}={f.attrs.get(key)!r}, manifest says {expected[key]!r}")
                if "length" in expected and length != expected["length"]:
                    problems.append(f"length {length}, manifest says {expected['length']}")
            if "action" in f and not np.all(np.isfinite(f["action"][:])):
                problems.append("action holds NaN/inf")
    except (OSError, KeyError, ValueError) as exc:
        problems.append(f"unreadable HDF5 ({type(exc).__name__}: {exc}); truncated or corrupted")
    return problems


def declared_shapes(manifest: dict) -> dict[str, tuple[int, int]] | None:
    """Each camera's (height, width) as the manifest declares them (`cameras`), or None."""
    cameras = manifest.get("cameras")
    if not isinstance(cameras, dict) or set(cameras) != set(C.CAMERAS):
        return None
    try:
        return {cam: (int(spec["height"]), int(spec["width"])) for cam, spec in cameras.items()}
    except (KeyError, TypeError, ValueError):
        return None


def kitchen_size_note(manifest: dict) -> str | None:
    """A note when the manifest's cameras are not the kitchen's at its image scale (a sound dataset,
    whose policies the kitchen cannot score), else None."""
    shapes, scale = declared_shapes(manifest), manifest_recording(manifest).image_scale
    try:
        kitchen = camera_shapes(scale)
    except ValueError:
        kitchen = None
    if shapes is None or shapes == kitchen:
        return None
    return (f"note: its images ({', '.join(f'{c} {h}x{w}' for c, (h, w) in shapes.items())}) are not the kitchen's "
            f"at image scale {scale:g}: it trains, but `mgu eval` cannot score a policy trained on it")


def validate(root: Path) -> dict[str, list[str]]:
    """Every bad file of the dataset at `root` with its problems; empty when all is sound.

    A file on disk that the manifest does not list counts as bad too.

    Raises:
        FileNotFoundError: `root` has no manifest (if it holds episode files, an unfinished
            generation: the message counts them and names unsound ones).
        ValueError: the manifest is not valid JSON.
    """
    root = Path(root)
    if not (root / MANIFEST).exists() and any(root.glob("*/episode_*.hdf5")):
        files = sorted(root.glob("*/episode_*.hdf5"))
        unsound = [p.relative_to(root).as_posix() for p in files if check_episode(p)]
        state = f"{len(unsound)} of them unsound ({', '.join(unsound[:3])})" if unsound else "all sound"
        raise FileNotFoundError(f"{root} has no {MANIFEST}: its generation did not finish ({len(files)} episode "
                                f"file(s), {state}); run `mgu demos --out {root}` again to complete it")
    manifest = read_manifest(root)
    bad: dict[str, list[str]] = {}
    listed = set()
    shapes = declared_shapes(manifest)
    for entry in manifest["episodes"]:
        listed.add(entry["file"])
        problems = check_episode(root / entry["file"], entry, manifest_recording(manifest).image_scale, shapes)
        if problems:
            bad[entry["file"]] = problems
    for path in root.rglob("*.hdf5"):
        rel = path.relative_to(root).as_posix()
        if rel not in listed:
            bad[rel] = ["extra file not listed in the manifest"]
    return bad
