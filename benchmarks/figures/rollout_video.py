"""`mgu video --run RUN --task T --rollout-seed S`: a policy rollout with its gate weights."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.figures.videos import compose_frame, write_video
from benchmarks.protocol.agents import make_agent
from benchmarks.protocol.rollout import run_rollout
from kitchen_sim.env import KitchenEnv


def rollout_video(run: Path, task: str, seed: int, out: Path, condition: str = "none") -> Path:
    """Roll out the checkpoint once and write the video (gate strips for MGU-family models).

    The frames are the views the policy received: under a condition, the changed ones.

    Args:
        run: a run folder (its `best/` checkpoint) or a checkpoint folder.
        out: the video file, .mp4 or .gif.
        condition: an observation condition of `benchmarks.protocol.conditions`.

    Returns:
        `out`.
    """
    agent = make_agent(f"run:{run}")
    with KitchenEnv(task, image_scale=agent.image_scale) as env:
        result = run_rollout(agent, env, seed, condition, record_frames=True)
    frames = []
    n = len(result["frames"])
    name = Path(run).name
    for t, views in enumerate(result["frames"]):
        gates = np.asarray(result["gates"][t]) if "gates" in result else None
        last = t == n - 1
        verdict = (" SUCCESS" if result["success"] else " FAILURE") if last else ""
        caption = f"{name}  {task}  seed {seed}  step {t + 1}/{n}{verdict}"
        frames.append(compose_frame(views, caption, gates, outcome=result["success"] if last else None))
    frames += [frames[-1]] * 5  # hold the verdict a moment
    return write_video(frames, out)
