"""The rollout runner: outcomes independent of the worker count, yardstick agents score as they
must, and an interrupted evaluation resumes from its cache."""

from __future__ import annotations

import json

import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.protocol import rollout
from benchmarks.protocol.rollout import evaluate
from kitchen_sim import TASK_NAMES
from kitchen_sim.seeds import EVALUATION


def test_outcomes_do_not_depend_on_the_worker_count(tmp_path):
    task = "ball_transport"
    one = evaluate("expert", [task], 2, workers=1, cache=tmp_path / "one", progress=False)
    two = evaluate("expert", [task], 2, workers=2, cache=tmp_path / "two", progress=False)
    assert [r["seed"] for r in one] == [r["seed"] for r in two] == EVALUATION.seeds("ball_transport", 2)
    for a, b in zip(one, two, strict=True):
        assert a["success"] == b["success"]
        assert a["stages"] == b["stages"]
        assert a["actions"] == b["actions"]


def test_random_policy_scores_zero(tmp_path):
    results = evaluate("random", TASK_NAMES, 1, cache=tmp_path, progress=False)
    assert len(results) == len(TASK_NAMES)
    assert sum(r["success"] for r in results) == 0
    assert len({json.dumps(r["actions"][0]) for r in results}) == len(TASK_NAMES)  # really random


def test_expert_scores_at_least_98_percent(tmp_path):
    results = evaluate("expert", TASK_NAMES, 2, cache=tmp_path, progress=False)
    assert len(results) == 2 * len(TASK_NAMES)
    failed = [(r["task"], r["seed"], r["stages"]) for r in results if not r["success"]]
    assert sum(r["success"] for r in results) / len(results) >= 0.98, failed
    assert not any(r["physics_unstable"] for r in results)


def test_interrupted_evaluation_resumes_from_the_cache(tmp_path, monkeypatch):
    task = "lid_closing"
    first = evaluate("expert", [task], 2, cache=tmp_path, progress=False)
    files = sorted(tmp_path.rglob("*.json"))
    assert len(files) == 2
    files[1].unlink()  # the second rollout had not finished when the run was interrupted
    (files[1].parent / f".{files[1].name}.123.tmp").write_text("{")  # its half-written file
    real, calls = rollout.run_rollout, []

    def counting(agent, env, seed, condition="none", record_frames=False):
        calls.append(seed)
        return real(agent, env, seed, condition, record_frames)

    monkeypatch.setattr(rollout, "run_rollout", counting)
    resumed = evaluate("expert", [task], 2, cache=tmp_path, progress=False)
    assert calls == [EVALUATION.seeds(task, 2)[1]], "only the unfinished rollout runs again"
    assert resumed == first

    def fail(*args, **kwargs):
        raise AssertionError("a cached rollout was run again")

    monkeypatch.setattr(rollout, "run_rollout", fail)
    assert evaluate("expert", [task], 2, cache=tmp_path, progress=False) == first


def test_unreadable_cache_entry_is_rerun(tmp_path):
    first = evaluate("expert", ["ball_transport"], 1, cache=tmp_path, progress=False)
    (path,) = tmp_path.rglob("*.json")
    path.write_text('{"task": ')  # truncated by a crash
    assert evaluate("expert", ["ball_transport"], 1, cache=tmp_path, progress=False) == first


def test_unknown_task_or_condition_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="valid tasks"):
        evaluate("expert", ["make_soup"], 1, cache=tmp_path, progress=False)
    with pytest.raises(ValueError, match="valid conditions"):
        evaluate("expert", ["ball_transport"], 1, conditions=["fog"], cache=tmp_path,
                 progress=False)
    with pytest.raises(ValueError, match="agent spec"):
        from benchmarks.protocol.agents import make_agent
        make_agent("oracle")


def test_the_cache_key_changes_with_the_policy_code_and_the_runner(monkeypatch):
    from pathlib import Path

    from benchmarks.protocol import agents

    before = agents.agent_fingerprint("expert")
    read = Path.read_bytes
    for edited in ("mgu_policy/mgu/gating.py", "benchmarks/protocol/conditions.py", "kitchen_sim/physics.py"):
        monkeypatch.setattr(Path, "read_bytes",
                            lambda self, e=edited: read(self) + (b"#" if self.as_posix().endswith(e) else b""))
        assert agents.agent_fingerprint("expert") != before, edited
    monkeypatch.setattr(Path, "read_bytes", read)
    assert agents.agent_fingerprint("expert") == before
