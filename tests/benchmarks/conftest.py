"""The benchmarks tests join the simulator and the runner; import kitchen_sim first (MUJOCO_GL)."""

import kitchen_sim  # noqa: F401
