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
