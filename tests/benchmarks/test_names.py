"""Names spelled in more than one place agree: variants (CLI, registry) and tasks."""

from __future__ import annotations

from benchmarks.cli import main as cli
from kitchen_sim import constants, tasks
from mgu_policy.rows import TABLE_ROWS, VARIANT_NAMES


def test_cli_variants_are_the_registry_in_order():
    assert tuple(cli.VARIANTS) == VARIANT_NAMES


def test_table_and_occlusion_run_the_seven_table_rows_by_default():
    table = cli.build_parser().parse_args(["table", "--data", "data"])
    occlusion = cli.build_parser().parse_args(["occlusion"])
    assert tuple(table.variants) == tuple(occlusion.variants) == TABLE_ROWS
    extra = cli.build_parser().parse_args(["table", "--data", "data", "--variants", "proposed_literal"])
    assert extra.variants == ["proposed_literal"]


def test_task_names_agree_in_order():
    assert constants.TASK_NAMES == tasks.TASK_NAMES == tuple(tasks.TASKS)


def test_the_command_line_lists_the_rows_without_loading_torch():
    import subprocess
    import sys

    code = "import sys, benchmarks.cli.main; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
