"""Which props a task never touches, and their drawn visual offsets (the `props_cm` factor).

A policy trained on a few dozen layouts can fit its episodes by recognising them from any prop
that happens to differ between them (`research.sensitivity --move`: the waist of the aiming
study's winner answers a moved frying pan in `lid_opening`, which never touches it). Rendering
copies of an episode with those props moved makes them useless as such cues while the actions
stay right, because the task neither touches them nor aims at them.

A prop is *free* for a task when it is not the task's target, not the anchor its goal rides on,
and not what the target rests on at the start; a prop and what rests on it move together
(lid A on the pot, lid B on the plate). Offsets are visual only: the physics that recorded the
episode is not run again, so a moved prop may be drawn overlapping another or the arm. One
approximation: `lid_opening`'s expert sets lid A down clear of lid B and the ball when either
stands near the goal (`LidOpening.goal_position`), so in those episodes a moved lid B or ball is
drawn where the expert's spot did not avoid it.
"""

from __future__ import annotations

import numpy as np

from kitchen_sim.tasks import make_task

PROP_GROUPS = (("pot", "lid_a"), ("pan",), ("plate", "lid_b"), ("ball",))  # a prop with what rests on it
SUPPORTS = {"lid_a": "pot", "lid_b": "plate"}  # what each lid rests on at the start


def free_groups(task: str) -> list[tuple[str, ...]]:
    """The prop groups `task` never touches nor aims at, in PROP_GROUPS order."""
    t = make_task(task)
    needed = {t.target, t.anchor, SUPPORTS.get(t.target)} - {None}
    return [group for group in PROP_GROUPS if not needed & set(group)]


def prop_offsets(rng: np.random.Generator, task: str, size_cm: float, exact: bool = False) -> dict[str, tuple[float, float]]:
    """(dx, dy) in metres for every body of `task`'s free groups, one offset per group: each
    coordinate uniform in +-`size_cm`, or with `exact` the full `size_cm` in a random direction.
    Two numbers are drawn per group either way, so `exact` does not shift later draws."""
    out = {}
    for group in free_groups(task):
        u = rng.uniform(-1.0, 1.0, size=2)
        if exact:
            u = u / max(float(np.linalg.norm(u)), 1e-12)
        offset = (float(u[0] * size_cm / 100), float(u[1] * size_cm / 100))
        out.update({body: offset for body in group})
    return out
