"""The single `mgu` command: every subcommand of the design exists and answers --help."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.cli.main import MAX_WORKERS, build_parser, main, parse_args, write_config

SUBCOMMANDS = ("doctor", "demos", "validate", "train", "eval", "table", "occlusion", "video",
               "plots", "report", "export", "perf", "convert", "rerender", "robustness")


def _subcommands() -> dict:
    parser = build_parser()
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return action.choices


def test_every_design_subcommand_exists():
    assert set(_subcommands()) == set(SUBCOMMANDS)


def test_top_level_help_exits_zero(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: mgu")
    for name in SUBCOMMANDS:
        assert name in out


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_subcommand_help_exits_zero(name, capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args([name, "--help"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: mgu {name}")


def test_help_names_debug_and_the_workers_cap(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = " ".join(capsys.readouterr().out.split())  # argparse wraps to the terminal's width
    assert "--debug" in out and f"--workers takes 1 to {MAX_WORKERS}" in out
    with pytest.raises(SystemExit):
        main(["eval", "--help"])
    assert f"processes, 1 to {MAX_WORKERS}" in " ".join(capsys.readouterr().out.split())


def test_no_subcommand_is_an_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2


def test_console_script_help():
    script = Path(sys.executable).with_name("mgu")
    if not script.exists():
        pytest.skip("the mgu console script is not installed in this environment")
    done = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "usage: mgu" in done.stdout


def test_argument_record_holds_paths_inside_lists(tmp_path):
    """`mgu perf --exported A B` passes a list of paths; the record must still be written."""
    argv = ["perf", "--exported", "runs/a", "runs/b", "--out", str(tmp_path / "my p.json")]
    write_config(tmp_path / "p_config.json", parse_args(argv))
    record = json.loads((tmp_path / "p_config.json").read_text())
    assert record["args"]["exported"] == ["runs/a", "runs/b"]
    assert record["command"] == f"mgu perf --exported runs/a runs/b --out '{tmp_path / 'my p.json'}'"
    assert "command_line" not in record["args"] and "func" not in record["args"]


def test_perf_json_says_which_command_measured_each_section(tmp_path, monkeypatch, capsys):
    from benchmarks.perf import simulator as perf_env
    from benchmarks.perf import speed as perf

    monkeypatch.setattr(perf_env, "measure_env", lambda: {"env_steps_per_s": 1.0})
    monkeypatch.setattr(perf, "policy_figures", lambda: {"act_ms": 2.0})
    out = tmp_path / "perf.json"
    assert main(["perf", "--what", "env", "--out", str(out)]) == 0
    assert main(["perf", "--what", "policy", "--out", str(out)]) == 0
    record = json.loads(out.read_text())
    assert record["env"] == {"env_steps_per_s": 1.0} and record["policy"] == {"act_ms": 2.0}
    assert record["commands"] == {"env": f"mgu perf --what env --out {out}",
                                  "policy": f"mgu perf --what policy --out {out}"}
    assert record["command"] == f"mgu perf --what policy --out {out}"
