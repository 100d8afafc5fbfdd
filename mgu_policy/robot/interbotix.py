"""Runtime commands -> Interbotix calls on a real WidowX-250 6DOF (wx250s); torch-free.

::

    rt = PolicyRuntime("EXPORT")
    robot = InterbotixAdapter(rt)            # creates InterbotixManipulatorXS("wx250s", ...)
    robot.start()                            # gripper pressure, gripper open
    robot.run_episode(lambda: {cam: prepare_frame(grab(cam), rt.camera(cam)) for cam in rt.cameras},
                      "lid_opening")

Each command (5 floats: waist, shoulder, elbow, wrist_angle in rad, finger position in m)
becomes:

- ``bot.arm.set_joint_positions(six, moving_time, accel_time, blocking=False)`` with the six
  arm-group joints in Interbotix order (waist, shoulder, elbow, forearm_roll, wrist_angle,
  wrist_rotate), the two joints the policy does not drive filled in from
  ``deploy["robot"]["fixed_joints"]`` (0 rad). ``moving_time`` / ``accel_time`` default to
  ``deploy["control"]`` (0.2 s / 0.1 s: a smooth profile each new command interrupts, one
  every 0.1 s; tune on the arm). Interbotix returns False, and does not move, when a target is
  outside the joint limits or asks for more than the velocity limit: the adapter then stops
  (see below) and raises :class:`RobotCommandError`.
- the gripper: the real one runs in PWM mode and can only close or open at a pressure, so the
  finger position is thresholded with hysteresis (``deploy["gripper"]``): below
  ``close_below_m`` (0.024 m) -> ``bot.gripper.grasp(delay=0)``, above ``open_above_m``
  (0.028 m) -> ``bot.gripper.release(delay=0)``, in between -> unchanged. A call is sent only
  when the state changes; ``delay=0`` keeps the 10 Hz loop from sleeping inside Interbotix (its
  default delay is 1 s). ROS 1's ``interbotix_xs_modules`` names them ``close``/``open``; both
  are accepted.

A command that is not finite or has the wrong shape sends nothing, stops and raises. "Stop"
is ``on_error="hold"`` (default): send nothing more, the servos hold the last accepted target,
which keeps a grasped object where it is; ``"sleep"`` also calls
``bot.arm.go_to_sleep_pose(blocking=False)``, which sweeps the arm back through the scene.
After a stop every further command raises until :meth:`InterbotixAdapter.reset_error`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from mgu_policy.robot.runtime import PolicyRuntime, load_deploy


class RobotCommandError(RuntimeError):
    """A command was refused (non-finite, wrong shape, or the arm returned False)."""


def make_bot(deploy: Mapping[str, Any]):
    """An ``InterbotixManipulatorXS`` for the export's robot (ROS 2 module path, then ROS 1).

    Raises:
        ImportError: ``interbotix_xs_modules`` is not installed (pass ``bot=`` instead).
    """
    robot = deploy["robot"]
    try:
        from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS  # ROS 2
        ros2 = True
    except ImportError:
        try:
            from interbotix_xs_modules.arm import InterbotixManipulatorXS  # ROS 1
            ros2 = False
        except ImportError as err:
            raise ImportError(
                "driving the real arm needs the Interbotix Python API (interbotix_xs_modules, "
                "from the interbotix_ros_toolboxes ROS package: install the Interbotix "
                "X-Series arm software and source its workspace), or pass bot= an object "
                "with the same arm and gripper methods") from err
    bot = InterbotixManipulatorXS(robot_model=robot["model"], group_name=robot["group_name"],
                                  gripper_name=robot["gripper_name"])
    if ros2:
        try:
            from interbotix_common_modules.common_robot.robot import robot_startup

            robot_startup()
        except ImportError:  # older ROS 2 releases spin the node themselves
            pass
    return bot


class InterbotixAdapter:
    """Sends runtime commands to an Interbotix arm at the control period.

    Args:
        runtime_or_deploy: a :class:`PolicyRuntime` (needed by :meth:`run_step` and
            :meth:`run_episode`), an export folder, a ``deploy.json`` path, or its dict.
        bot: an ``InterbotixManipulatorXS`` (or anything with ``arm.set_joint_positions``,
            ``arm.go_to_sleep_pose``, ``gripper.set_pressure``, ``gripper.grasp`` /
            ``release``); created with :func:`make_bot` when None.
        moving_time, accel_time: override ``deploy["control"]`` (s).
        on_error: ``"hold"`` or ``"sleep"``, see the module docstring.
    """

    def __init__(self, runtime_or_deploy: PolicyRuntime | str | os.PathLike | Mapping[str, Any],
                 bot: Any = None, *, moving_time: float | None = None,
                 accel_time: float | None = None, on_error: str = "hold") -> None:
        if isinstance(runtime_or_deploy, PolicyRuntime):
            self.runtime: PolicyRuntime | None = runtime_or_deploy
            self.deploy = runtime_or_deploy.deploy
        else:
            self.runtime = None
            self.deploy = load_deploy(runtime_or_deploy)
        if on_error not in ("hold", "sleep"):
            raise ValueError(f"on_error must be 'hold' or 'sleep', got {on_error!r}")
        self.on_error = on_error
        robot, control, action = self.deploy["robot"], self.deploy["control"], self.deploy["action"]
        self.joint_names: tuple[str, ...] = tuple(robot["joint_names"])
        self.action_names: tuple[str, ...] = tuple(action["names"])
        self.fixed_joints: dict[str, float] = dict(robot["fixed_joints"])
        driven = [n for n in self.action_names if n in self.joint_names]
        if sorted(driven + list(self.fixed_joints)) != sorted(self.joint_names):
            raise ValueError(f"deploy.json: policy joints {driven} and fixed joints "
                             f"{list(self.fixed_joints)} must cover {list(self.joint_names)}")
        self._arm_index = [self.action_names.index(n) if n in driven else -1
                           for n in self.joint_names]
        self._gripper_index = self.action_names.index("gripper")
        self.low = np.asarray(action["low"], np.float64)
        self.high = np.asarray(action["high"], np.float64)
        self.period = float(control["period_s"])
        self.moving_time = float(control["moving_time_s"] if moving_time is None else moving_time)
        self.accel_time = float(control["accel_time_s"] if accel_time is None else accel_time)
        g = self.deploy["gripper"]
        self.close_below, self.open_above = float(g["close_below_m"]), float(g["open_above_m"])
        self.pressure = float(g["pressure"])
        self.bot = make_bot(self.deploy) if bot is None else bot
        self.gripper_closed: bool | None = None  # unknown until the first gripper call
        self.stopped = False
        self.error: str | None = None
        self.overruns = 0

    # ------------------------------------------------------------------ safety
    def stop(self, reason: str) -> None:
        """Refuse further commands; with ``on_error="sleep"`` also send the arm to sleep."""
        self.stopped = True
        self.error = reason
        if self.on_error == "sleep":
            self.bot.arm.go_to_sleep_pose(blocking=False)

    def reset_error(self) -> None:
        """Accept commands again after a stop (once the cause is understood)."""
        self.stopped = False
        self.error = None

    def _fail(self, reason: str) -> None:
        self.stop(reason)
        raise RobotCommandError(f"{reason}; the arm was stopped ({self.on_error})")

    # ------------------------------------------------------------------ commands
    def start(self) -> None:
        """Set the gripper pressure and open the gripper (before an episode)."""
        self.bot.gripper.set_pressure(self.pressure)
        self._gripper(close=False)

    def joint_targets(self, command: np.ndarray) -> list[float]:
        """The six arm-group targets (Interbotix order) for a 5-float command."""
        return [float(command[i]) if i >= 0 else float(self.fixed_joints[name])
                for i, name in zip(self._arm_index, self.joint_names, strict=True)]

    def _gripper(self, close: bool) -> None:
        g = self.bot.gripper
        if close:
            (g.grasp if hasattr(g, "grasp") else g.close)(delay=0.0)
        else:
            (g.release if hasattr(g, "release") else g.open)(delay=0.0)
        self.gripper_closed = close

    def send(self, command: np.ndarray) -> list[float]:
        """Send one command; returns the six joint targets sent.

        Raises:
            RobotCommandError: stopped earlier, a bad command (nothing is sent), or the arm
                refused the targets (the arm is stopped first).
        """
        if self.stopped:
            raise RobotCommandError(f"the adapter is stopped ({self.error}); call "
                                    "reset_error() to resume")
        command = np.asarray(command, dtype=np.float64)
        if command.shape != (len(self.action_names),):
            self._fail(f"command must have shape ({len(self.action_names)},) "
                       f"({', '.join(self.action_names)}), got {command.shape}")
        if not np.isfinite(command).all():
            self._fail(f"non-finite command {command.tolist()}")
        command = np.clip(command, self.low, self.high)
        targets = self.joint_targets(command)
        ok = self.bot.arm.set_joint_positions(targets, moving_time=self.moving_time,
                                              accel_time=self.accel_time, blocking=False)
        if ok is not True:
            self._fail(f"set_joint_positions({[round(t, 4) for t in targets]}) returned {ok!r} "
                       "(a target outside the joint limits or faster than the velocity limit)")
        finger = command[self._gripper_index]
        if finger < self.close_below and self.gripper_closed is not True:
            self._gripper(close=True)
        elif finger > self.open_above and self.gripper_closed is not False:
            self._gripper(close=False)
        return targets

    def run_step(self, images: Mapping[str, np.ndarray | None], task: str | int) -> np.ndarray:
        """One runtime step and its command sent; returns the command."""
        if self.runtime is None:
            raise RuntimeError("run_step needs the adapter built from a PolicyRuntime")
        try:
            command = self.runtime.step(images, task)
        except Exception as err:  # non-finite output, bad frames: stop, then re-raise
            self.stop(f"the runtime failed: {err}")
            raise
        self.send(command)
        return command

    def run_episode(self, get_images: Callable[[], Mapping[str, np.ndarray | None]],
                    task: str | int, steps: int | None = None, *,
                    clock: Callable[[], float] = time.monotonic,
                    sleep: Callable[[float], None] = time.sleep) -> list[np.ndarray]:
        """``steps`` (default ``deploy["control"]["episode_steps"]``) control steps, one per
        period on an absolute schedule; a step that overruns its period starts the next at
        once and is counted in ``overruns``. Returns the commands sent."""
        steps = int(self.deploy["control"]["episode_steps"] if steps is None else steps)
        if self.runtime is None:
            raise RuntimeError("run_episode needs the adapter built from a PolicyRuntime")
        self.runtime.reset()
        commands = []
        next_time = clock()
        for _ in range(steps):
            commands.append(self.run_step(get_images(), task))
            next_time += self.period
            wait = next_time - clock()
            if wait > 0:
                sleep(wait)
            else:
                self.overruns += 1
                next_time = clock()
        return commands
