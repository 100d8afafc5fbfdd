"""The Interbotix adapter against a recording fake with the Interbotix method names."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from mgu_policy.robot.interbotix import InterbotixAdapter, RobotCommandError
from mgu_policy.robot.runtime import NonFiniteOutputError, PolicyRuntime
from tests.mgu_policy.export_helpers import SMALL_MGU, random_images


class FakeBot:
    """Records every call, in order, into ``calls``; ``arm_returns`` feeds the arm's booleans."""

    def __init__(self, arm_returns=None):
        self.calls: list[tuple] = []
        self.arm_returns = list(arm_returns or [])
        bot = self

        class Arm:
            def set_joint_positions(self, joint_positions, moving_time=None, accel_time=None,
                                    blocking=True):
                bot.calls.append(("set_joint_positions", list(joint_positions), moving_time,
                                  accel_time, blocking))
                return bot.arm_returns.pop(0) if bot.arm_returns else True

            def go_to_sleep_pose(self, moving_time=None, accel_time=None, blocking=True):
                bot.calls.append(("go_to_sleep_pose", blocking))
                return True

        class Gripper:
            def set_pressure(self, pressure):
                bot.calls.append(("set_pressure", pressure))

            def grasp(self, delay=1.0):
                bot.calls.append(("grasp", delay))

            def release(self, delay=1.0):
                bot.calls.append(("release", delay))

        self.arm, self.gripper = Arm(), Gripper()

    def names(self):
        return [c[0] for c in self.calls]


@pytest.fixture
def runtime(exported):
    _, out = exported("proposed", **SMALL_MGU)
    return PolicyRuntime(out)


@pytest.fixture
def deploy(runtime):
    return json.loads((runtime.export_dir / "deploy.json").read_text())


def test_episode_calls_in_order_with_fixed_joints(runtime):
    bot = FakeBot()
    robot = InterbotixAdapter(runtime, bot)
    robot.start()
    assert bot.calls == [("set_pressure", 0.5), ("release", 0.0)]
    shapes = {c: s[:2] for c, s in runtime.image_shapes.items()}
    rng = np.random.default_rng(0)
    now = [0.0]
    sleeps = []

    def sleep(dt):
        sleeps.append(dt)
        now[0] += dt

    commands = robot.run_episode(lambda: random_images(shapes, rng), "lid_opening", steps=5,
                                 clock=lambda: now[0], sleep=sleep)
    arm = [c for c in bot.calls if c[0] == "set_joint_positions"]
    assert len(arm) == 5
    for call, command in zip(arm, commands, strict=True):
        _, joints, moving_time, accel_time, blocking = call
        assert len(joints) == 6
        np.testing.assert_allclose(joints, [command[0], command[1], command[2], 0.0,
                                            command[3], 0.0], rtol=0, atol=1e-7)
        assert (moving_time, accel_time, blocking) == (0.2, 0.1, False)
    assert sleeps == pytest.approx([0.1] * 5)  # one command per control period
    assert robot.overruns == 0


def test_gripper_threshold_with_hysteresis(deploy):
    bot = FakeBot()
    robot = InterbotixAdapter(deploy, bot)
    arm = [0.0, -0.5, 0.8, 1.0]
    for finger in (0.037, 0.030, 0.025, 0.020, 0.015, 0.027, 0.030, 0.036):
        robot.send(np.array([*arm, finger]))
    grip = [c for c in bot.calls if c[0] in ("grasp", "release")]
    # opens at 0.037, closes once it drops below 0.024, opens again above 0.028
    assert grip == [("release", 0.0), ("grasp", 0.0), ("release", 0.0)]
    names = bot.names()
    assert names.index("grasp") == names.index("set_joint_positions", 4) + 1  # after step 4


@pytest.mark.parametrize("on_error, stop_call", [("hold", None), ("sleep", "go_to_sleep_pose")])
def test_false_return_stops_and_raises(deploy, on_error, stop_call):
    bot = FakeBot(arm_returns=[True, False])
    robot = InterbotixAdapter(deploy, bot, on_error=on_error)
    command = np.array([0.0, -0.5, 0.8, 1.0, 0.037])
    robot.send(command)
    with pytest.raises(RobotCommandError, match="returned False"):
        robot.send(command)
    assert robot.stopped
    expected = ["set_joint_positions", "release", "set_joint_positions"]
    assert bot.names() == expected + ([stop_call] if stop_call else [])
    n = len(bot.calls)
    with pytest.raises(RobotCommandError, match="stopped"):
        robot.send(command)
    assert len(bot.calls) == n  # nothing more was sent
    robot.reset_error()
    robot.send(command)
    assert len(bot.calls) == n + 1


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_command_sends_nothing(deploy, bad):
    bot = FakeBot()
    robot = InterbotixAdapter(deploy, bot)
    with pytest.raises(RobotCommandError, match="non-finite"):
        robot.send(np.array([0.0, bad, 0.8, 1.0, 0.02]))
    assert bot.calls == [] and robot.stopped
    with pytest.raises(RobotCommandError, match="shape"):
        InterbotixAdapter(deploy, bot).send(np.zeros(6))
    assert bot.calls == []


def test_runtime_failure_stops_before_sending(runtime):
    bot = FakeBot()
    robot = InterbotixAdapter(runtime, bot)

    class NaNSession:
        def run(self, names, feeds):
            return [np.full(s, np.nan, np.float32) for s in ((5,), (16,), (3, 16))]

    runtime._session = NaNSession()
    shapes = {c: s[:2] for c, s in runtime.image_shapes.items()}
    with pytest.raises(NonFiniteOutputError):
        robot.run_step(random_images(shapes, np.random.default_rng(0)), 0)
    assert bot.calls == [] and robot.stopped


def test_commands_are_clipped_before_sending(deploy):
    bot = FakeBot()
    InterbotixAdapter(deploy, bot).send(np.array([0.0, 3.0, 0.8, 1.0, 0.02]))
    assert bot.calls[0][1][1] == pytest.approx(1.98968)


def test_missing_interbotix_gives_a_clear_error(deploy, monkeypatch):
    monkeypatch.setitem(sys.modules, "interbotix_xs_modules", None)
    with pytest.raises(ImportError, match="interbotix_xs_modules.*bot="):
        InterbotixAdapter(deploy)
