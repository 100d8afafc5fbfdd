"""The benchmarks tests join the simulator and the runner: kitchen_sim first (MUJOCO_GL)."""

import kitchen_sim  # noqa: F401
