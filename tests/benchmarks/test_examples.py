"""The plug-in examples in `examples/` run through `mgu eval` and do what their docstrings say."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.protocol.rules import policy_observation
from kitchen_sim.env import KitchenEnv
from tests.benchmarks.test_cli_errors import run_cli

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
TASKS = ("lid_opening", "ball_transport")


def eval_example(tmp: Path, policy: str, arg: str, capsys) -> list[dict]:
    """`mgu eval` of an example on TASKS, one rollout each: the cached rollouts (with their actions)."""
    code, err = run_cli(["eval", "--policy", f"{EXAMPLES / policy}", "--policy-arg", arg, "--tasks", *TASKS,
                         "--rollouts", "1", "--workers", "1", "--cache", str(tmp / "cache"),
                         "--out", str(tmp / "eval.json")], capsys)
    assert code == 0, err
    summary = json.loads((tmp / "eval.json").read_text())["summary"]
    assert summary["overall"]["n"] == len(TASKS) and summary["overall"]["errors"] == 0
    cached = {}
    for path in (tmp / "cache").rglob("*.json"):
        result = json.loads(path.read_text())
        cached[result["task"]] = result
    return [cached[t] for t in TASKS]


def test_mean_replay_replays_the_mean_training_demonstration(tmp_path, small_dataset, capsys):
    rollouts = eval_example(tmp_path, "mean_replay.py:MeanReplay", f"data={small_dataset}", capsys)
    manifest = json.loads((small_dataset / "manifest.json").read_text())
    for r in rollouts:
        demos = []
        for episode in manifest["episodes"]:
            if episode["task"] == r["task"] and episode["split"] == "train":
                with h5py.File(small_dataset / episode["file"]) as f:
                    demos.append(f["action"][:])
        np.testing.assert_allclose(r["actions"], np.mean(demos, axis=0)[:len(r["actions"])], atol=1e-6)
        assert r["steps"] == 60


def test_the_onnx_example_is_fitted_here_and_runs_the_file_it_was_given(tmp_path, small_dataset, capsys):
    for module in ("onnx", "onnxruntime"):
        pytest.importorskip(module, reason=f'the ONNX example needs {module}: pip install -e ".[export]"')
    model = tmp_path / "ridge.onnx"
    done = subprocess.run([sys.executable, str(EXAMPLES / "fit_onnx_policy.py"), "--data", str(small_dataset),
                           "--out", str(model)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rollouts = eval_example(tmp_path, "onnx_policy.py:OnnxPolicy", f"model={model}", capsys)

    sys.path.insert(0, str(EXAMPLES))
    try:
        from onnx_policy import OnnxPolicy
    finally:
        sys.path.remove(str(EXAMPLES))
    policy = OnnxPolicy(str(model))
    for r in rollouts:  # its first action is the file's answer to the first observation
        env = KitchenEnv(r["task"])
        obs, _ = env.reset(seed=r["seed"])
        first = policy.act(policy_observation(obs, r["task"], "vision"))
        env.close()
        np.testing.assert_allclose(r["actions"][0], first, atol=1e-3)
        assert len({tuple(a) for a in r["actions"]}) > 1  # closed loop: the images move it
