"""Names spelled in more than one place agree: variants (CLI, registry) and tasks."""

from __future__ import annotations

from benchmarks import cli
from kitchen_sim import constants, tasks
from mgu_policy.variants import VARIANT_NAMES


def test_cli_variants_are_the_registry_in_order():
    assert tuple(cli.VARIANTS) == VARIANT_NAMES


def test_task_names_agree_in_order():
    assert constants.TASK_NAMES == tasks.TASK_NAMES == tuple(tasks.TASKS)
