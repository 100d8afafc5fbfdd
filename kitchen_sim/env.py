"""KitchenEnv: the Gymnasium environment of the five kitchen tasks."""

from __future__ import annotations

from typing import Any

from kitchen_sim import render  # chooses MUJOCO_GL before mujoco is imported

# isort: split

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from kitchen_sim import constants as C
from kitchen_sim.image_scale import camera_shapes
from kitchen_sim.layout import Layout
from kitchen_sim.physics import KitchenPhysics
from kitchen_sim.protocols import DEFAULT_PROTOCOL, check_protocol, draw_layout
from kitchen_sim.scene import load_model
from kitchen_sim.tasks import StageTracker, make_task
from kitchen_sim.visual import ViewRenderer, VisualPerturbation


class KitchenEnv(gym.Env):
    """A WidowX-250 6DOF in a toy kitchen, watched by a top, a side and a hand camera.

    ## Task
    One of `lid_opening`, `pan_transport`, `ball_transport`, `lid_closing`, `lid_transport`
    (see `kitchen_sim.tasks`): grasp a designated object by friction and carry it to its goal.

    ## Action Space
    `Box(5,)`, float32, absolute joint targets, reached with a linear ramp over the first half
    of each 0.1 s control period (like the real arm's time-profiled position mode):

    | index | name        | unit | range              |
    |-------|-------------|------|--------------------|
    | 0     | waist       | rad  | [-3.14158, 3.14158] |
    | 1     | shoulder    | rad  | [-1.88496, 1.98968] |
    | 2     | elbow       | rad  | [-2.14675, 1.60570] |
    | 3     | wrist_angle | rad  | [-1.74533, 2.14675] |
    | 4     | gripper     | m    | [0.015, 0.037] finger position; pad gap = 2 a - 0.018 |

    forearm_roll and wrist_rotate are held at 0 (the paper fixed two joints). Actions outside
    the range are clipped; a wrong shape or a NaN/inf raises `ValueError`.

    ## Observation Space
    `Dict(pixels=Dict(top=(48, 48, 3), side=(48, 64, 3), hand=(48, 64, 3)) uint8,
    agent_pos=(5,) float32)`. `agent_pos` is the measured joint state in the action's order and
    units: for experts, tests and logging, never a policy input.

    ## Starting State
    The arm at its home keyframe (gripper down, open). Every object at its nominal spot shifted
    by U(-2.5, 2.5) cm in x and y; the pan turned by U(-0.15, 0.15) rad; the lids offset by
    U(-4, 4) mm on the pot and the plate (`kitchen_sim.layout`). All drawn from `np_random`.

    ## Rewards and Episode End
    Reward is 1.0 on a step where the task is accomplished, else 0. Episodes are truncated after
    60 control steps; they never terminate early on success (the object must still be at its
    goal at the last step). They terminate when the physics becomes unstable, with
    `info["physics_unstable"] = True`.

    ## Vector envs
    `gymnasium.make_vec(id, num_envs=N, vectorization_mode="async")` runs each env in a process
    of its own; its renderer (a GL context) is made there, lazily, on its first render. After
    this process has rendered, pass `vector_kwargs={"context": "spawn"}`: a forked child cannot
    use EGL again (it raises `RenderBackendError`).

    ## Reset options
    `{"occluder": "top" | "side"}` stands an opaque panel in the scene in front of that camera.
    `{"visual": VisualPerturbation}` (or its JSON) renders the episode with moved cameras, other
    light and colours, or distractors (`kitchen_sim.visual`): the images only, never the physics.
    `{"layout_spread": S}` draws the objects' offsets from S times the usual range (0 to 2; for
    recording demonstrations on wider layouts, `mgu demos --layout-spread`; the benchmark uses 1).
    Each reset without an option undoes it.

    ## Info
    `is_success` (strict: lifted, placed at the goal, at rest for the last 0.5 s, touched by no
    robot geom; a goal on the pan counts only while the pan stays where it started), `stages`
    (`reached`, `grasped`, `lifted` latch; `placed`, `released` are the current state), `step`,
    `task`. Stepping past the 60th step raises `ResetNeeded`.

    Args:
        task: task name.
        render_mode: None or "rgb_array" (the three views tiled left to right).
        supersample: render each view this many times larger and area-average it down.
        image_scale: the images' size in units of the benchmark's (`kitchen_sim.image_scale`;
            1, the paper's 48x48 and 48x64; 2, 96x96 and 96x128), the field of view unchanged.
        protocol: which starting layouts the episodes are drawn from (`kitchen_sim.protocols`):
            1, the paper's (default), or 2, layouts a blind policy cannot guess.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": int(round(1 / C.CONTROL_PERIOD))}

    def __init__(self, task: str = "lid_opening", render_mode: str | None = None, supersample: int = 1,
                 image_scale: float = 1.0, protocol: int = DEFAULT_PROTOCOL):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.protocol = check_protocol(protocol)
        self.task = make_task(task)
        self.task_index = C.TASK_NAMES.index(task)
        self.render_mode = render_mode
        self.camera_shapes = camera_shapes(image_scale)
        self.image_scale = float(image_scale)
        self.physics = KitchenPhysics(load_model())
        self._renderer = render.CameraRenderer(self.physics.model, supersample)
        self.action_space = spaces.Box(C.ACTION_LOW, C.ACTION_HIGH, dtype=np.float32)
        # (key, space) pairs, not dicts: gymnasium sorts a dict's keys; the contract's order is
        # pixels (top, side, hand), agent_pos
        self.observation_space = spaces.Dict([
            ("pixels", spaces.Dict([(cam, spaces.Box(0, 255, (*self.camera_shapes[cam], 3), np.uint8))
                                    for cam in C.CAMERAS])),
            ("agent_pos", spaces.Box(np.r_[C.ACTION_LOW[:4] - 0.2, 0.0].astype(np.float32),
                                     np.r_[C.ACTION_HIGH[:4] + 0.2, 0.05].astype(np.float32),
                                     dtype=np.float32)),
        ])
        self.layout: Layout | None = None
        self._views: ViewRenderer | None = None  # made on the first perturbed reset
        self._perturbed = False
        self._tracker: StageTracker | None = None
        self._steps = 0

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.layout = draw_layout(self.protocol, self.np_random, float((options or {}).get("layout_spread", 1.0)))
        self.physics.reset(self.layout)
        if options and options.get("occluder"):
            self.physics.place_occluder(options["occluder"])
        self._set_visual((options or {}).get("visual"))
        self._tracker = StageTracker(self.task, self.physics, self.layout)
        self._steps = 0
        stages, success = self._tracker.update()
        return self._observation(), self._info(stages, success)

    def step(self, action):
        if self._tracker is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if self._steps >= C.EPISODE_STEPS:
            raise gym.error.ResetNeeded(f"the episode ended after {C.EPISODE_STEPS} steps; call reset() to start another")
        action = self._validate(action)
        self.physics.step(action)
        self._steps += 1
        if self.physics.is_unstable():
            info = self._info({s: False for s in ("reached", "grasped", "lifted", "placed", "released")}, False)
            info["physics_unstable"] = True
            self._tracker = None  # force a reset
            return self._blank_observation(), 0.0, True, False, info
        stages, success = self._tracker.update()
        truncated = self._steps >= C.EPISODE_STEPS
        return self._observation(), float(success), False, truncated, self._info(stages, success)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return tile_views(self.render_views())

    def close(self):
        self._renderer.close()
        if self._views is not None:
            self._views.close()

    def _set_visual(self, perturbation: VisualPerturbation | dict | None) -> None:
        if isinstance(perturbation, dict):
            perturbation = VisualPerturbation.from_json(perturbation)
        self._perturbed = perturbation is not None and not perturbation.nominal
        if self._perturbed:
            if self._views is None:
                self._views = ViewRenderer(self._renderer.supersample, self.image_scale)
            self._views.apply(perturbation)

    # ------------------------------------------------------------------ helpers
    def render_views(self) -> dict[str, np.ndarray]:
        """The three camera images of the current state (under the reset's visual perturbation)."""
        d = self.physics.data
        if self._perturbed:
            return self._views.render(d.qpos, d.qvel, d.mocap_pos, d.mocap_quat)
        return {cam: self._renderer.render(d, cam, *self.camera_shapes[cam]) for cam in C.CAMERAS}

    def _observation(self) -> dict[str, Any]:
        return {"pixels": self.render_views(), "agent_pos": self.physics.arm_state()}

    def _blank_observation(self) -> dict[str, Any]:
        pixels = {cam: np.zeros((*self.camera_shapes[cam], 3), np.uint8) for cam in C.CAMERAS}
        return {"pixels": pixels, "agent_pos": np.zeros(5, np.float32)}

    def _info(self, stages: dict[str, bool], success: bool) -> dict[str, Any]:
        return {"is_success": success, "stages": stages, "step": self._steps, "task": self.task.name}

    @staticmethod
    def _validate(action) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (len(C.ACTION_NAMES),):
            raise ValueError(f"action must have shape (5,) = {C.ACTION_NAMES}, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action contains NaN or inf: {a.tolist()}; the arm cannot be sent non-finite targets")
        return np.clip(a, C.ACTION_LOW, C.ACTION_HIGH)


def tile_views(views: dict[str, np.ndarray]) -> np.ndarray:
    """Camera images side by side (top, side, hand), padded to the tallest."""
    height = max(v.shape[0] for v in views.values())
    padded = [np.pad(v, ((0, height - v.shape[0]), (0, 0), (0, 0))) for v in views.values()]
    return np.concatenate(padded, axis=1)


class EnvPool:
    """One `KitchenEnv` per task (and image scale), built on first use and kept (each holds a model and a renderer):
    what a process that runs many episodes owns, instead of building an env per episode.

    An env from the pool is shared by every later episode of its task and scale: change what an episode
    sees by wrapping the env (as `benchmarks.protocol.conditions` does), not by changing it.
    """

    def __init__(self):
        self._envs: dict[tuple[str, float, int], KitchenEnv] = {}

    def get(self, task: str, image_scale: float = 1.0, protocol: int = DEFAULT_PROTOCOL) -> KitchenEnv:
        """The pool's env for `task` rendering at `image_scale` under `protocol` (an unknown task,
        a bad scale or an unknown protocol raises an error that names the valid ones)."""
        key = (task, float(image_scale), check_protocol(protocol))
        if key not in self._envs:
            self._envs[key] = KitchenEnv(task, image_scale=image_scale, protocol=protocol)
        return self._envs[key]

    def close(self) -> None:
        """Close every env (their renderers); the pool can be used again afterwards."""
        for env in self._envs.values():
            env.close()
        self._envs.clear()

    def __enter__(self) -> EnvPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
