"""Plug-in policies for the tests, good and bad, loaded by `mgu eval --policy tests/benchmarks/plugins.py:NAME`."""

from __future__ import annotations

import numpy as np

HOME = [0.0, -0.179, 0.3679, 1.3819, 0.037]  # kitchen_sim.constants.HOME_ACTION, as a plug-in would write it
TASKS = ("lid_opening", "pan_transport", "ball_transport", "lid_closing", "lid_transport")
SHAPES = {"top": (48, 48, 3), "side": (48, 64, 3), "hand": (48, 64, 3)}


class Hold:
    """Holds the home pose, `offset` added to the waist; counts its steps."""

    def __init__(self, offset: float = 0.0, label: str = ""):
        self.offset, self.label, self.step = offset, label, 0

    def reset(self, task: str) -> None:
        self.task, self.step = task, 0

    def act(self, observation):
        self.step += 1
        return [HOME[0] + self.offset, *HOME[1:]]


class VisionOnly(Hold):
    """Fails (an error rollout) unless it sees exactly the vision track's inputs."""

    def act(self, observation):
        assert set(observation) == {"pixels", "task", "task_onehot"}, sorted(observation)
        assert observation["task"] == self.task
        assert observation["task_onehot"].tolist() == [float(t == self.task) for t in TASKS]
        for cam, shape in SHAPES.items():
            image = observation["pixels"][cam]
            assert image.shape == shape and image.dtype == np.uint8 and not image.flags.writeable
        return super().act(observation)


class ProprioSees(Hold):
    """Fails unless the joint state is there too, as 5 floats."""

    def act(self, observation):
        assert set(observation) == {"pixels", "task", "task_onehot", "agent_pos"}, sorted(observation)
        assert observation["agent_pos"].shape == (5,)
        return super().act(observation)


class WrongShape(Hold):
    def act(self, observation):
        return super().act(observation)[:4]


class NaNAtStep2(Hold):
    def act(self, observation):
        action = super().act(observation)
        return [float("nan"), *action[1:]] if self.step == 3 else action


class RaisesOnLidOpening(Hold):
    """Raises at step 3 of lid_opening only; every other task runs to its end."""

    def act(self, observation):
        if self.task == "lid_opening" and self.step == 3:
            return 1 / 0
        return super().act(observation)


class RaisesInReset(Hold):
    def reset(self, task):
        raise RuntimeError("no camera calibration")


class BrokenInit(Hold):
    def __init__(self):
        raise RuntimeError("weights missing")


class NoAct:
    def reset(self, task):
        pass


class ResetTakesNothing(Hold):
    def reset(self):
        pass


class NeedsModel(Hold):
    def __init__(self, model: str):
        super().__init__()
        self.model = model


def not_a_class():
    return Hold()


class ExitsAtStep1(Hold):
    """Calls sys.exit() inside act(): one error rollout, not the end of the evaluation."""

    def act(self, observation):
        if self.step == 1:
            import sys

            sys.exit(3)
        return super().act(observation)


class HugeAction(Hold):
    """Returns 1e300, finite in float64 but infinite in the env's float32."""

    def act(self, observation):
        return [1e300, *HOME[1:]]


class SlowAtStep2(Hold):
    """Thinks for 30 s at step 2: past any sensible per-step limit."""

    def act(self, observation):
        if self.step == 2:
            import time

            time.sleep(30)
        return super().act(observation)


class Chatty(Hold):
    """Prints on every call: its output goes to stderr, never into the results on stdout."""

    def reset(self, task):
        print("CHATTY reset")
        super().reset(task)

    def act(self, observation):
        print("CHATTY act")
        return super().act(observation)


class HardExitsAtStep1(Hold):
    """Calls os._exit() inside act(), which would end the evaluation's process: one error rollout."""

    def act(self, observation):
        if self.step == 1:
            import os

            os._exit(3)
        return super().act(observation)


class KillsItselfAtStep2OnLids(Hold):
    """Kills its own process (SIGKILL) at step 2 of the lid tasks: a worker that dies mid-rollout."""

    def act(self, observation):
        if self.step == 2 and self.task.startswith("lid"):
            import os
            import signal

            os.kill(os.getpid(), signal.SIGKILL)
        return super().act(observation)
