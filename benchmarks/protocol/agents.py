"""What the rollout runner can drive, each named by a spec string that workers rebuild it from.

A trained checkpoint (`run:PATH`), an exported policy (`export:PATH`), the scripted expert
(`expert`, privileged), the blind floor (`blind:DATA`, DATA's mean demonstration replayed,
`benchmarks.protocol.floors`), uniformly random actions (`random`) or a plug-in policy
(`policy:{...}`, `benchmarks.protocol.plugin`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from benchmarks.protocol.agent_base import Agent, PolicyError  # noqa: F401  (PolicyError: re-exported for callers)
from kitchen_sim import constants as C
from kitchen_sim.image_scale import image_scale_of


class ExpertAgent(Agent):
    """The scripted expert: reads the true state (not a policy; a yardstick for the runner)."""

    def begin(self, env) -> None:
        from kitchen_sim.experts import ScriptedExpert

        self.expert = ScriptedExpert(env.task, env.physics, env.layout)

    def act(self, obs):
        return self.expert.act()

    def after_step(self):
        self.expert.observe()


class RandomAgent(Agent):
    """Uniform actions within the action bounds, from a generator seeded by the env's reset."""

    def begin(self, env) -> None:
        self.rng = np.random.default_rng(env.np_random.integers(1 << 31))

    def act(self, obs):
        return self.rng.uniform(C.ACTION_LOW, C.ACTION_HIGH).astype(np.float32)


class PolicyAgent(Agent):
    """A trained policy from `mgu_policy` (sees only the images and the task).

    Loading refuses (ValueError) a policy trained on cameras, image sizes or a task list other
    than the kitchen's; a policy trained on larger (or smaller) images of the kitchen
    (`mgu demos --image-scale`) is evaluated at its own size.
    """

    def __init__(self, run_dir: Path):
        import torch

        from mgu_policy.checkpoint import load

        torch.set_num_threads(1)
        self.policy = load(run_dir)
        self.policy.eval()
        config = self.policy.config
        missing = [c for c in config.camera_names if c not in C.CAMERAS]
        if missing:  # the policy would see them as blanked views, every step
            raise ValueError(f"{run_dir} was trained with camera(s) {', '.join(missing)} that the kitchen does not "
                             f"have (available: {', '.join(C.CAMERAS)}); evaluate a policy trained on `mgu demos` data")
        self.image_scale = kitchen_image_scale(run_dir, config.image_shapes)
        if tuple(config.task_names) != C.TASK_NAMES:
            raise ValueError(f"{run_dir} was trained on tasks {list(config.task_names)}, the kitchen numbers "
                             f"{list(C.TASK_NAMES)}: evaluate a policy trained on `mgu demos` data")

    def begin(self, env) -> None:
        self.task_index = env.task_index
        self.policy.reset()

    def act(self, obs):
        return self.policy.act(obs["pixels"], self.task_index)

    def telemetry(self):
        return self.policy.telemetry()


class ExportedAgent(Agent):
    """An exported policy run by the torch-free runtime, as the real robot would run it."""

    def __init__(self, export_dir: Path):
        from mgu_policy.robot.runtime import PolicyRuntime

        self.runtime = PolicyRuntime(export_dir)
        self.image_scale = kitchen_image_scale(export_dir, {c: s[:2] for c, s in self.runtime.image_shapes.items()})

    def begin(self, env) -> None:
        self.task = env.task.name
        self.runtime.reset()

    def act(self, obs):
        return self.runtime.step(obs["pixels"], self.task)

    def telemetry(self):
        return self.runtime.telemetry()


def mgu_run_policy(parser, run: Path):
    """The MGU-family policy of a run folder's ``best/`` for a probe's command line, in eval mode;
    ``parser.error`` (exit 2, one line) when there is none or it is another model."""
    if not (Path(run) / "best").exists():
        parser.error(f"{run} holds no trained checkpoint (no best/); train one with `mgu train`")
    policy = PolicyAgent(Path(run) / "best").policy
    from mgu_policy.mgu.model import MGUPolicy

    if not isinstance(policy, MGUPolicy):
        parser.error(f"{run} is not an MGU-family policy: the probe reads its view latents")
    return policy.eval()


def kitchen_image_scale(source: Path, shapes: dict) -> float:
    """The image scale a policy from `source` was trained at, from its (height, width) per camera.

    Raises:
        ValueError: the shapes are not the kitchen's cameras at one scale (`kitchen_sim.image_scale`).
    """
    try:
        return image_scale_of(shapes)
    except ValueError as err:
        raise ValueError(f"{source} was trained on images the kitchen does not render ({err}): evaluate a "
                         f"policy trained on `mgu demos` data") from None


def make_agent(spec: str) -> Agent:
    """The agent a spec string names: `run:DIR`, `export:DIR`, `expert`, `blind:DATA`, `random` or `policy:{...}`.

    Raises:
        ValueError: an unknown spec, or a plug-in that cannot be loaded (`benchmarks.protocol.plugin.PluginError`).
    """
    from benchmarks.protocol.floors import BLIND_KIND, MeanReplayAgent
    from benchmarks.protocol.plugin import PLUGIN_KIND, PluginAgent

    kind, _, path = spec.partition(":")
    if kind == BLIND_KIND:
        return MeanReplayAgent(Path(path))
    if kind == PLUGIN_KIND:
        return PluginAgent(spec)
    if kind == "expert":
        return ExpertAgent()
    if kind == "random":
        return RandomAgent()
    if kind == "run":
        return PolicyAgent(checkpoint_dir(Path(path)))
    if kind == "export":
        return ExportedAgent(Path(path))
    raise ValueError(f"unknown agent spec {spec!r}; use run:DIR, export:DIR, expert, blind:DATA, random or a plug-in "
                     "(`mgu eval --policy MODULE:CLASS`)")


def checkpoint_dir(run: Path) -> Path:
    """A run folder's selected checkpoint (`RUN/best`), or the folder itself if it is one."""
    for candidate in (run / "best", run):
        if (candidate / "config.json").is_file() and (candidate / "model.safetensors").is_file():
            return candidate
    raise FileNotFoundError(f"{run} holds no checkpoint: expected {run}/best/ or {run}/ with config.json "
                            "and model.safetensors (train one with `mgu train`)")


def code_fingerprint() -> str:
    """A hash of the code and assets a rollout's outcome depends on besides the agent's weights.

    The simulator (every `.py` file of `kitchen_sim/`, and `assets/*.xml`), the policies (every
    `.py` file of `mgu_policy/`) and the scoring protocol (every `.py` file of `benchmarks/protocol/`).
    """
    import benchmarks
    import kitchen_sim
    import mgu_policy

    sim = Path(kitchen_sim.__file__).resolve().parent
    policy = Path(mgu_policy.__file__).resolve().parent
    runner = Path(benchmarks.__file__).resolve().parent
    files = [*sim.rglob("*.py"), *(sim.parent / "assets").glob("*.xml"), *policy.rglob("*.py"),
             *(runner / "protocol").rglob("*.py")]
    digest = hashlib.sha256()
    for p in sorted(files):
        digest.update(p.relative_to(sim.parent).as_posix().encode())
        digest.update(p.read_bytes())
    return digest.hexdigest()


def agent_fingerprint(spec: str) -> str:
    """A short hash of what the agent is and of the code it runs with, for caching rollouts.

    For `run:` and `export:` specs, what it is means its files (.json, .safetensors, .onnx; for a
    run, those of the checkpoint `checkpoint_dir` picks); for a plug-in, its class, arguments,
    track, source and the files its arguments name (`benchmarks.protocol.plugin.plugin_identity`); the code
    is `code_fingerprint`.

    Raises:
        FileNotFoundError: a run holds no checkpoint, or an export folder none of those files.
    """
    from benchmarks.protocol.plugin import PLUGIN_KIND, plugin_identity

    kind, _, path = spec.partition(":")
    digest = hashlib.sha256(kind.encode())
    digest.update(code_fingerprint().encode())
    if kind == PLUGIN_KIND:
        digest.update(plugin_identity(spec))
    elif path:
        root = checkpoint_dir(Path(path)) if kind == "run" else Path(path)
        files = sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in (".json", ".safetensors", ".onnx")
                       and "training_state" not in p.parts)
        if not files:
            raise FileNotFoundError(f"{root} holds no checkpoint (config.json + model.safetensors)")
        for p in files:
            digest.update(p.relative_to(root).as_posix().encode())
            digest.update(p.read_bytes())
    return digest.hexdigest()[:16]
