"""Files and folders a run writes follow the umask like every other tool (#35 item 10), not 0600/0700."""

from __future__ import annotations

import os
import stat

import pytest

import kitchen_sim  # noqa: F401  (before mujoco)


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _modes(root):
    return {p.relative_to(root).as_posix(): stat.S_IMODE(p.stat().st_mode) for p in root.rglob("*")}


def test_a_dataset_and_a_training_run_and_an_export_are_shareable(tmp_path, umask_022):
    from kitchen_sim.generate import generate
    from mgu_policy.export.writer import export
    from mgu_policy.training.loop import train
    from tests.mgu_policy.synthetic import SMALL_ARCH, write_dataset

    data = tmp_path / "data"
    generate(data, per_task=2, val_per_task=1, tasks=["ball_transport"], workers=1, progress=False)
    tiny = write_dataset(tmp_path / "tiny")
    train(tiny, "proposed", tmp_path / "run", epochs=1, overrides=dict(SMALL_ARCH), progress=False)
    export(tmp_path / "run" / "best", tmp_path / "export")
    for root in (data, tmp_path / "run", tmp_path / "export"):
        for name, mode in _modes(root).items():
            want = 0o755 if (root / name).is_dir() else 0o644
            assert mode == want, f"{root.name}/{name}: {oct(mode)}, want {oct(want)}"
