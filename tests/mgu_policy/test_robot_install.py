"""The robot computer's install (README, "On the real WidowX-250"): a fresh venv with numpy,
onnxruntime and this project installed without its dependencies runs an export, and has
neither torch nor MuJoCo."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

from mgu_policy.robot.runtime import PolicyRuntime
from tests.mgu_policy.export_helpers import SMALL_ACT, SMALL_MGU

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
SOURCES = ("pyproject.toml", "README.md", "kitchen_sim", "mgu_policy", "benchmarks")
STEPS = 5
# What pip prints when no index answers: its retries' connection errors, and (with retries
# off) an index that lists no version at all of numpy, the version this very venv runs.
OFFLINE = ("NewConnectionError", "Failed to establish a new connection", "Network is unreachable",
           "Temporary failure in name resolution", "Name or service not known",
           "ConnectTimeoutError", "ProxyError", "connection error", "(from versions: none)")

ROBOT_SCRIPT = textwrap.dedent("""
    import importlib, json, sys
    import numpy as np
    import mgu_policy
    from mgu_policy.robot.interbotix import InterbotixAdapter  # noqa: F401
    from mgu_policy.robot.runtime import PolicyRuntime

    importable = []
    for name in ("torch", "mujoco"):
        try:
            importlib.import_module(name)
        except ImportError:
            continue
        importable.append(name)
    commands = {}
    for export_dir in sys.argv[1:]:
        rt = PolicyRuntime(export_dir)
        rng = np.random.default_rng(7)
        steps = []
        for t in range(STEPS):
            images = {c: rng.integers(0, 256, size=s, dtype=np.uint8)
                      for c, s in rt.image_shapes.items()}
            steps.append(rt.step(images, rt.task_names[t % len(rt.task_names)]).tolist())
        commands[export_dir] = steps
    print(json.dumps({"importable": importable, "package": mgu_policy.__file__,
                      "torch_loaded": "torch" in sys.modules, "commands": commands}))
""").replace("STEPS", str(STEPS))


def _run(args: list, what: str, **kwargs) -> subprocess.CompletedProcess:
    """Run a command; skip when pip found no package index, fail on any other error."""
    result = subprocess.run(args, capture_output=True, text=True, timeout=900, **kwargs)
    if result.returncode != 0:
        output = result.stdout + result.stderr
        if any(marker in output for marker in OFFLINE):
            pytest.skip(f"pip cannot reach a package index ({what}): "
                        f"{output.strip().splitlines()[-1]}")
        pytest.fail(f"{what} failed (exit {result.returncode}):\n{output[-4000:]}")
    return result


def _same_commands(rt: PolicyRuntime) -> list:
    """The robot script's rollout, here in the development venv."""
    rng = np.random.default_rng(7)
    steps = []
    for t in range(STEPS):
        images = {c: rng.integers(0, 256, size=s, dtype=np.uint8)
                  for c, s in rt.image_shapes.items()}
        steps.append(rt.step(images, rt.task_names[t % len(rt.task_names)]))
    return steps


def test_robot_venv_runs_an_export_without_torch_or_mujoco(exported, tmp_path):
    exports = [exported("proposed", **SMALL_MGU)[1], exported("act", **SMALL_ACT)[1]]
    # pip builds a wheel inside the source folder (build/, *.egg-info): build from a copy so
    # that the test leaves the checkout as it was.
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(REPO / name, src / name)
    venv = tmp_path / "robot-venv"
    python = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    _run([sys.executable, "-m", "venv", str(venv)], "python -m venv", env=env)
    # The README's recipe, with the versions the development venv has (pip's cache serves them).
    _run([str(python), "-m", "pip", "install", "--quiet", f"numpy=={version('numpy')}",
          f"onnxruntime=={version('onnxruntime')}"], "pip install numpy onnxruntime", env=env)
    _run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", str(src)],
         "pip install --no-deps the project", env=env)

    run_dir = tmp_path / "run"  # an empty working directory: nothing importable from the cwd
    run_dir.mkdir()
    result = _run([str(python), "-c", ROBOT_SCRIPT, *map(str, exports)], "the robot script",
                  cwd=run_dir, env=env)
    report = json.loads(result.stdout.strip().splitlines()[-1])

    assert report["importable"] == [], f"{report['importable']} installed in the robot venv"
    assert not report["torch_loaded"]
    assert Path(report["package"]).is_relative_to(venv), report["package"]
    for export_dir in exports:
        got = np.array(report["commands"][str(export_dir)], np.float32)
        assert got.shape == (STEPS, 5) and np.isfinite(got).all()
        expected = np.stack(_same_commands(PolicyRuntime(export_dir)))
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)
