"""Every probe of a trained run replays the episodes under the protocol the run was trained on."""

import json

import pytest

import benchmarks.protocol.agents as agents
import kitchen_sim.env
from research import grasp_diagnosis, latent_probe, placement


class Asked(Exception):
    """Raised by the fake env pool once a probe has asked for its first env."""


class FakePool:
    asked: list = []

    def __init__(self, *args, **kwargs):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def close(self):
        pass

    def get(self, task, image_scale=1.0, protocol=1):
        FakePool.asked.append(protocol)
        raise Asked


class FakeAgent:
    image_scale = 1.0


@pytest.fixture
def protocol2_run(tmp_path, monkeypatch):
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({"protocol": 2}))
    monkeypatch.setattr(agents, "make_agent", lambda spec: FakeAgent())
    monkeypatch.setattr(kitchen_sim.env, "EnvPool", FakePool)
    FakePool.asked = []
    return run


def test_placement_probes_a_protocol_2_run_under_protocol_2(protocol2_run, monkeypatch):
    monkeypatch.setattr(placement, "EnvPool", FakePool)
    with pytest.raises(Asked):
        placement.probe(f"run:{protocol2_run}", ["lid_opening"], 1)
    assert FakePool.asked == [2]


def test_grasp_diagnosis_compares_on_the_runs_protocol(protocol2_run):
    with pytest.raises(Asked):
        grasp_diagnosis.compare(protocol2_run, ["lid_opening"], 1)
    assert FakePool.asked == [2]


def test_latent_probe_records_the_expert_under_the_asked_protocol(monkeypatch):
    asked = []

    def record(task, seed, render, envs, protocol=1):
        asked.append(protocol)
        raise Asked

    monkeypatch.setattr(latent_probe, "record_episode", record)
    views = type("Views", (), {"model": None, "close": lambda self: None})
    monkeypatch.setattr(latent_probe, "ViewRenderer", lambda image_scale: views())
    monkeypatch.setattr(latent_probe.SceneIndex, "build", staticmethod(lambda model: None))
    monkeypatch.setattr(latent_probe, "EnvPool", FakePool)
    shapes = {"top": (48, 48), "side": (48, 64), "hand": (48, 64)}
    policy = type("Policy", (), {"config": type("Config", (), {"image_shapes": shapes})()})()
    with pytest.raises(Asked):
        latent_probe.collect(policy, ["lid_opening"], 1, protocol=2)
    assert asked == [2]
