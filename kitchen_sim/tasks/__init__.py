"""The five tasks, registered once in the paper's Table I order; Gymnasium ids derive from this registry."""

from __future__ import annotations

from kitchen_sim.tasks.ball_transport import BallTransport
from kitchen_sim.tasks.base import STAGES, StageTracker, Task
from kitchen_sim.tasks.lid_closing import LidClosing
from kitchen_sim.tasks.lid_opening import LidOpening
from kitchen_sim.tasks.lid_transport import LidTransport
from kitchen_sim.tasks.pan_transport import PanTransport

TASKS: dict[str, type[Task]] = {
    cls.name: cls for cls in (LidOpening, PanTransport, BallTransport, LidClosing, LidTransport)
}
TASK_NAMES = tuple(TASKS)


class UnknownTaskError(KeyError):
    """A task name that is not registered."""

    def __str__(self) -> str:
        return str(self.args[0])


def make_task(name: str) -> Task:
    """The task called `name`; an unknown name raises an error listing the valid ones."""
    if name not in TASKS:
        raise UnknownTaskError(f"unknown task {name!r}; valid tasks: {', '.join(TASKS)}")
    return TASKS[name]()


def gym_id(name: str) -> str:
    """`lid_opening` -> `KitchenSim/LidOpening-v0`."""
    return "KitchenSim/" + "".join(part.capitalize() for part in name.split("_")) + "-v0"


__all__ = ["STAGES", "TASKS", "TASK_NAMES", "StageTracker", "Task", "UnknownTaskError", "gym_id", "make_task"]
