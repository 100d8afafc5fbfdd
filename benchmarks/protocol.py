"""The benchmark protocol in code: its version, the tracks and what a policy sees on each.

`docs/benchmark_protocol.md` is the same rules in words; its version line is tested against
PROTOCOL_VERSION, which every result file carries.
"""

from __future__ import annotations

import numpy as np

from kitchen_sim import constants as C

PROTOCOL_VERSION = "1.0"  # protocol 1's; a result of protocol P carries "P.0" (`protocol_version`)
ROLLOUTS_PER_TASK = 10  # the least a reported result uses: the first 10 evaluation seeds of each task

TRACKS = {  # a plug-in policy's track -> what its observation holds
    "vision": "the three camera images and the task (name and one-hot)",
    "proprio": "the vision track's inputs and the measured joint state (agent_pos)",
}
PRIVILEGED = "privileged"  # the scripted expert's label: it reads the simulator's true state
TRACK_NOTES = {  # every track a result can carry -> what it means for comparing results
    "vision": "the agent saw the three images and the task only",
    "proprio": "the policy saw the joint state too: compare only with proprio-track results",
    PRIVILEGED: "the scripted expert reads the simulator's true state: a yardstick, not a policy",
}
TASK_ONEHOTS = np.eye(len(C.TASK_NAMES), dtype=np.float32)


def policy_observation(obs: dict, task: str, track: str) -> dict:
    """What a plug-in policy on `track` sees of the env's observation `obs`, read-only.

    Args:
        obs: the env's observation (`pixels`, `agent_pos`).
        task: the episode's task name.
        track: "vision" or "proprio".

    Returns:
        `{"pixels": {camera: uint8 (H, W, 3)}, "task": name, "task_onehot": float32 (5,)}`, and on
        the proprio track `"agent_pos"`: float32 (5,), the joint state in the action's order.
    """
    seen = {"pixels": {cam: _frozen(obs["pixels"][cam]) for cam in C.CAMERAS}, "task": task,
            "task_onehot": _frozen(TASK_ONEHOTS[C.TASK_NAMES.index(task)])}
    if track == "proprio":
        seen["agent_pos"] = _frozen(obs["agent_pos"])
    return seen


def _frozen(array: np.ndarray) -> np.ndarray:
    copy = np.array(array)
    copy.flags.writeable = False
    return copy


def agent_track(spec: str) -> str:
    """The track an agent's results belong to: a plug-in's own, `privileged` for the expert,
    `vision` for the rest (the project's policies see the images and the task only)."""
    from benchmarks.plugin import PLUGIN_KIND, parse_spec

    kind = spec.partition(":")[0]
    if kind == PLUGIN_KIND:
        return parse_spec(spec)["track"]
    return PRIVILEGED if kind == "expert" else "vision"


def protocol_version(protocol: int = 1) -> str:
    """The version string a result of `protocol` carries: "1.0" (the paper's layouts), "2.0"."""
    from kitchen_sim.protocols import check_protocol

    return PROTOCOL_VERSION if check_protocol(protocol) == 1 else f"{protocol}.0"


def agent_protocol(spec: str) -> int | None:
    """The protocol a trained policy's episodes were drawn under (`summary.json`'s `protocol`, 1
    where absent), or None for an agent that was not trained on a dataset (expert, plug-ins)."""
    import json
    from pathlib import Path

    kind, _, body = spec.partition(":")
    if kind != "run":
        return None
    summary = Path(body) / "summary.json"
    try:
        return int(json.loads(summary.read_text()).get("protocol", 1))
    except (OSError, ValueError, AttributeError, TypeError):
        return 1


def check_agent_protocol(spec: str, protocol: int) -> None:
    """A ValueError when `spec` is a policy trained under another protocol than `protocol`."""
    trained = agent_protocol(spec)
    if trained is not None and trained != protocol:
        raise ValueError(f"{spec.partition(':')[2]} was trained on protocol {trained}'s episodes and cannot be "
                         f"scored under protocol {protocol}: give --protocol {trained}")


def result_labels(spec: str, protocol: int = 1) -> dict:
    """What every result file says about what it scored: the protocol version, the track and
    the agent's fingerprint (`benchmarks.agents.agent_fingerprint`, also its cache key); and
    `image_scale` for an agent that saw images of another size than the benchmark's (a policy
    trained on `mgu demos --image-scale` data), whose results compare only with that size's."""
    from benchmarks.agents import agent_fingerprint, make_agent

    labels = {"protocol_version": protocol_version(protocol), "track": agent_track(spec), "fingerprint": agent_fingerprint(spec)}
    scale = make_agent(spec).image_scale
    if scale != 1.0:
        labels["image_scale"] = scale
    return labels
