"""The benchmarks tests join the simulator and the runner: kitchen_sim first (MUJOCO_GL)."""

import kitchen_sim  # noqa: F401

# isort: split

import pytest

from kitchen_sim.generate import generate


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory):
    """Two expert episodes per task (one validation), shared by the tests that train."""
    root = tmp_path_factory.mktemp("table_data") / "data"
    generate(root, per_task=2, val_per_task=1, workers=1, progress=False)
    return root
