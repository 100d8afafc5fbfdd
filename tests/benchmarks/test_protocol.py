"""The written protocol (docs/benchmark_protocol.md) says what the code does, and the observation of
each track holds exactly what the protocol allows."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli.main import build_parser
from benchmarks.protocol.labels import agent_track
from benchmarks.protocol.rules import PROTOCOL_VERSION, ROLLOUTS_PER_TASK, TRACKS, policy_observation
from kitchen_sim import constants as C
from kitchen_sim import seeds
from kitchen_sim.physics import REST_ANGULAR_SPEED, REST_LINEAR_SPEED
from kitchen_sim.tasks import base, lid_closing, lid_opening, lid_transport, pan_transport

DOC = (Path(__file__).resolve().parents[2] / "docs" / "benchmark_protocol.md").read_text()
TEXT = " ".join(DOC.split())  # line breaks read as spaces


def test_the_document_carries_the_versions_every_result_file_carries():
    from benchmarks.protocol.labels import protocol_version
    from kitchen_sim.protocols import PROTOCOLS

    versions = [protocol_version(p) for p in PROTOCOLS]
    assert versions[0] == PROTOCOL_VERSION
    assert re.search(r"\*\*Versions (\S+) and (\S+)\.\*\*", DOC).groups() == tuple(versions)
    for version in versions:
        assert f'`"{version}"`' in DOC
        assert f"| {version} |" in DOC  # the version history has its row


@pytest.mark.parametrize("number, unit", [
    (C.EPISODE_STEPS, "control steps"), (C.CONTROL_PERIOD, "s"), (ROLLOUTS_PER_TASK, "per task"),
    (100 * base.LIFT_HEIGHT, "cm above"), (base.REST_TIME, "s the object"), (1000 * base.REST_DRIFT, "mm"),
    (100 * REST_LINEAR_SPEED, "cm/s"), (REST_ANGULAR_SPEED, "rad/s"), (100 * base.ANCHOR_TOLERANCE, "cm of where"),
    (100 * lid_opening.GOAL_RADIUS, "cm of the goal spot"), (100 * lid_closing.CENTRE_TOLERANCE, "cm of the frying"),
    (-100 * pan_transport.BELOW_COUNTER, "cm below the counter"), (-100 * lid_transport.BELOW_COUNTER, "cm below the"),
])
def test_the_numbers_of_the_document_are_the_codes(number, unit):
    assert f"{number:g} {unit}" in TEXT


def test_the_seed_ranges_of_the_document_are_the_codes():
    for r in seeds.RANGES.values():
        formula = r.help.split(" for task k")[0].split(" seeds ", 1)[1]
        assert re.search(rf"\| {r.name} \| {re.escape(formula)} \| {r.capacity:,} \|", DOC), r.name


def test_the_default_rollouts_are_the_protocols():
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction").choices
    for command in ("eval", "table"):
        assert sub[command].get_default("rollouts") == ROLLOUTS_PER_TASK


def test_every_track_is_in_the_document():
    for track in (*TRACKS, "privileged"):
        assert f"`{track}`" in DOC


@pytest.fixture(scope="module")
def observation():
    pixels = {cam: np.full((*C.CAMERA_SHAPES[cam], 3), 7, np.uint8) for cam in C.CAMERAS}
    return {"pixels": pixels, "agent_pos": np.arange(5, dtype=np.float32)}


def test_the_vision_observation_holds_the_images_and_the_task_only(observation):
    seen = policy_observation(observation, "ball_transport", "vision")
    assert set(seen) == {"pixels", "task", "task_onehot"} and set(seen["pixels"]) == set(C.CAMERAS)
    assert seen["task"] == "ball_transport" and seen["task_onehot"].tolist() == [0, 0, 1, 0, 0]
    with pytest.raises(ValueError, match="read-only"):
        seen["pixels"]["top"][0, 0, 0] = 1
    assert observation["pixels"]["top"][0, 0, 0] == 7


def test_the_proprio_observation_adds_the_joint_state(observation):
    seen = policy_observation(observation, "lid_opening", "proprio")
    assert set(seen) == {"pixels", "task", "task_onehot", "agent_pos"}
    assert seen["agent_pos"].tolist() == [0, 1, 2, 3, 4] and not seen["agent_pos"].flags.writeable


def test_results_are_labelled_with_their_track():
    from benchmarks.protocol.plugin import plugin_spec

    assert agent_track("expert") == "privileged"
    assert agent_track("run:runs/x") == agent_track("random") == "vision"
    assert agent_track(plugin_spec("m:P", {}, "proprio")) == "proprio"
