"""Every seed range of the benchmark, its bounds and what it is for, in one place.

Each range gives task k a block of `capacity` consecutive seeds starting at
`start + k * task_stride + offset`. The blocks of all ranges and tasks are disjoint (tested),
so a model is never tuned, selected or trained on the episodes it is scored on:

| range      | seeds of task k                  | per task | for                              |
|------------|----------------------------------|----------|----------------------------------|
| demo       | 100,000 k + i                    | 100,000  | expert demonstrations            |
| evaluation | 1,000,000 + 10,000 k + i         | 10,000   | reported results (paired)        |
| selection  | 2,000,000 + 10,000 k + i         | 1,000    | choosing checkpoints in training |
| tuning     | 2,000,000 + 10,000 k + 1,000 + i | 9,000    | choosing hyperparameters         |
"""

from __future__ import annotations

from dataclasses import dataclass

from kitchen_sim.constants import TASK_NAMES


@dataclass(frozen=True)
class SeedRange:
    """A block of `capacity` seeds per task; `help` says what the range is for.

    Task k's i-th seed is `start + k * task_stride + offset + i`, k counted in TASK_NAMES order.
    """

    name: str
    start: int
    task_stride: int
    offset: int
    capacity: int
    help: str

    def first(self, task: str) -> int:
        """The first seed of `task` in this range."""
        if task not in TASK_NAMES:
            raise ValueError(f"unknown task {task!r}; valid tasks: {', '.join(TASK_NAMES)}")
        return self.start + TASK_NAMES.index(task) * self.task_stride + self.offset

    def seeds(self, task: str, n: int, skip: int = 0) -> list[int]:
        """Seeds `skip` .. `skip + n - 1` of `task` in this range.

        Raises:
            ValueError: `n` or `skip` is negative, the seeds run past the range's end, or `task`
                is unknown.
        """
        if n < 0 or skip < 0:
            raise ValueError(f"{self.name} seeds: n and skip must be >= 0, got n={n}, skip={skip}")
        if skip + n > self.capacity:
            raise ValueError(f"{self.name} seeds: {self.capacity} per task, asked for seeds {skip}..{skip + n - 1} of "
                             f"{task!r}; ask for at most {self.capacity - skip}")
        base = self.first(task) + skip
        return list(range(base, base + n))

    def contains(self, task: str, seed: int) -> bool:
        """Whether `seed` is one of the seeds of `task` in this range."""
        return 0 <= seed - self.first(task) < self.capacity


DEMO = SeedRange("demo", 0, 100_000, 0, 100_000,
                 "demonstration seeds 100,000 k + i for task k (below 1,000,000; never evaluated on).")
EVALUATION = SeedRange("evaluation", 1_000_000, 10_000, 0, 10_000,
                       "evaluation seeds 1,000,000 + 10,000 k + i for task k (reported results; the same "
                       "list for every model; never used for demos, selection or tuning).")
SELECTION = SeedRange("selection", 2_000_000, 10_000, 0, 1_000,
                      "selection seeds 2,000,000 + 10,000 k + i for task k (choosing a checkpoint during "
                      "training; not results).")
TUNING = SeedRange("tuning", 2_000_000, 10_000, 1_000, 9_000,
                   "tuning seeds 2,000,000 + 10,000 k + 1,000 + i for task k (choosing hyperparameters; "
                   "not results).")

RANGES: dict[str, SeedRange] = {r.name: r for r in (DEMO, EVALUATION, SELECTION, TUNING)}
ROLLOUT_RANGES = ("evaluation", "tuning")  # what `mgu eval --seed-range` may score on


def seed_range(name: str) -> SeedRange:
    """The range called `name`; an unknown name raises an error listing the valid ones."""
    if name not in RANGES:
        raise ValueError(f"unknown seed range {name!r}; valid: {', '.join(RANGES)}")
    return RANGES[name]


def range_of(task: str, seed: int) -> str | None:
    """Which range `seed` of `task` belongs to (None if none)."""
    return next((r.name for r in RANGES.values() if r.contains(task, seed)), None)
