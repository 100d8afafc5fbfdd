"""Many cheaply rendered layouts: camera images of fresh starting layouts with their layout targets.

For perception pre-training and the encoder-alone localisation probe: each frame is a new layout
(an env reset on a demonstration seed far past the ones `mgu demos` records), the arm either at
home or in an arm pose drawn from a given pool (e.g. the measured joints of a dataset's
episodes, so the images look like those a policy meets), rendered by kinematics only (nothing is
simulated; an arm pose may overlap an object it would have pushed). Targets are
`kitchen_sim.layout_targets`' 14 numbers of the same state.
"""

from __future__ import annotations

import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.env import EnvPool
from kitchen_sim.image_scale import camera_shapes
from kitchen_sim.layout_targets import LAYOUT_DIM, layout_from_qpos
from kitchen_sim.protocols import DEFAULT_PROTOCOL
from kitchen_sim.recording_settings import RecordingSettings
from kitchen_sim.scene import SceneIndex
from kitchen_sim.seeds import DEMO
from kitchen_sim.visual import ViewRenderer

SEED_SKIP = 50_000  # demonstration seeds from the 50,001st of each task: past every dataset's


def render_layouts(n: int, *, skip: int = 0, arm_poses: np.ndarray | None = None,
                   image_scale: float = 1.0, seed: int = 0, protocol: int = DEFAULT_PROTOCOL,
                   layout_spread: float = 1.0) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """``n`` frames of ``n`` layouts: ``({camera: uint8 (n, H, W, 3)}, float32 (n, 14))``.

    Args:
        n: frames (layouts), taken round-robin over the five tasks' seed blocks.
        skip: frames to skip first (a second, disjoint set: ``skip`` = the first set's ``n``).
        arm_poses: optional ``(P, 5)`` waist, shoulder, elbow, wrist_angle, finger positions;
            each frame takes one at random (``seed``); None keeps the home pose.
        image_scale: as `kitchen_sim.image_scale`.
        seed: the draw of the arm poses.
        protocol: which starting layouts are drawn (`kitchen_sim.protocols`).
        layout_spread: protocol 1's position range in units of the benchmark's (as `mgu demos
            --layout-spread`).

    Raises:
        ValueError: ``n`` < 1, ``arm_poses`` not ``(P, 5)`` finite, or an unknown protocol or a
            spread protocol 2 does not take (`RecordingSettings`' check).
    """
    if n < 1 or skip < 0:
        raise ValueError(f"render_layouts needs n >= 1 and skip >= 0, got n={n}, skip={skip}")
    if arm_poses is not None:
        arm_poses = np.asarray(arm_poses, dtype=np.float64)
        if arm_poses.ndim != 2 or arm_poses.shape[1] != 5 or not np.isfinite(arm_poses).all():
            raise ValueError(f"arm_poses must be finite (P, 5) joint positions, got shape {arm_poses.shape}")
    settings = RecordingSettings(protocol=protocol, layout_spread=layout_spread)  # checks both
    options = {"layout_spread": settings.layout_spread}
    shapes = camera_shapes(image_scale)
    images = {cam: np.zeros((n, *shapes[cam], 3), np.uint8) for cam in C.CAMERAS}
    targets = np.zeros((n, LAYOUT_DIM), np.float32)
    rng = np.random.default_rng([seed, 29])
    views = ViewRenderer(image_scale=image_scale)
    index = SceneIndex.build(views.model)
    left, right = (views.model.joint(j).qposadr[0] for j in C.FINGER_JOINTS)
    try:
        with EnvPool() as envs:
            for i in range(n):
                k = skip + i
                task = C.TASK_NAMES[k % len(C.TASK_NAMES)]
                env = envs.get(task, protocol=settings.protocol)
                env.reset(seed=DEMO.seeds(task, 1, skip=SEED_SKIP + k // len(C.TASK_NAMES))[0], options=options)
                qpos = env.physics.data.qpos.copy()
                if arm_poses is not None:
                    pose = arm_poses[rng.integers(len(arm_poses))]
                    qpos[index.arm_qpos[:4]] = pose[:4]
                    qpos[left], qpos[right] = pose[4], -pose[4]  # the right finger's range is mirrored
                frame = views.render(qpos, np.zeros(views.model.nv))
                for cam in C.CAMERAS:
                    images[cam][i] = frame[cam]
                targets[i] = layout_from_qpos(qpos[None])[0]
    finally:
        views.close()
    return images, targets


def dataset_arm_poses(data_dir, split: str = "train") -> np.ndarray:
    """Every measured arm pose ``(P, 5)`` of a dataset's ``split`` (its episodes' ``/observations/qpos``).

    Raises:
        ValueError: the dataset has no episode of that split.
    """
    from pathlib import Path

    import h5py

    from kitchen_sim.dataset import read_manifest

    root = Path(data_dir)
    manifest = read_manifest(root)
    poses = []
    for e in manifest["episodes"]:
        if e.get("split") == split:
            with h5py.File(root / e["file"], "r") as f:
                poses.append(f["observations/qpos"][()])
    if not poses:
        raise ValueError(f"{root} has no {split!r} episodes to take arm poses from")
    return np.concatenate(poses).astype(np.float64)


def dataset_pretrain_fn(data_dir):
    """The ``pretrain_fn`` of `mgu_policy.training.loop.train` for a dataset: ``n`` -> ``render_layouts(n)``
    at the dataset's image scale, under its protocol and layout spread, the arm in poses drawn from
    its training episodes (read when called: a run that does not pre-train never touches the
    simulator)."""
    def render(n: int):
        from kitchen_sim.dataset import manifest_recording, read_manifest

        recording = manifest_recording(read_manifest(data_dir))
        return render_layouts(n, arm_poses=dataset_arm_poses(data_dir), image_scale=recording.image_scale,
                              protocol=recording.protocol, layout_spread=recording.layout_spread)

    return render
