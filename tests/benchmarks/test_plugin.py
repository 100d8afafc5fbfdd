"""Plug-in policies through `mgu eval --policy`: what each track passes, and a clear message for each
way a plug-in can be bad, with the summary still written when the failure is inside a rollout."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import kitchen_sim  # noqa: F401  (first imported by conftest.py, before mujoco)
from benchmarks.protocol import rollout
from benchmarks.protocol.agents import agent_fingerprint
from benchmarks.protocol.plugin import PluginAgent, plugin_spec, spec_label
from benchmarks.protocol.rules import PROTOCOL_VERSION
from kitchen_sim import constants as C
from kitchen_sim.seeds import EVALUATION
from tests.benchmarks.test_cli_errors import run_cli

PLUGINS = Path(__file__).with_name("plugins.py")


def eval_argv(tmp: Path, name: str, *extra: str, tasks=("ball_transport",), rollouts: int = 1) -> list[str]:
    return ["eval", "--policy", f"{PLUGINS}:{name}", "--tasks", *tasks, "--rollouts", str(rollouts),
            "--workers", "1", "--cache", str(tmp / "cache"), "--out", str(tmp / "eval.json"), *extra]


def written(tmp: Path) -> dict:
    return json.loads((tmp / "eval.json").read_text())


def test_the_vision_track_never_passes_the_joint_state(tmp_path, capsys):
    argv = eval_argv(tmp_path, "VisionOnly", rollouts=2)
    argv[argv.index("--workers") + 1] = "2"  # pool workers rebuild the plug-in from its spec
    code, err = run_cli(argv, capsys)
    assert code == 0, err
    result = written(tmp_path)
    assert result["summary"]["overall"]["n"] == 2
    assert result["summary"]["overall"]["errors"] == 0, [r.get("error") for r in result["rollouts"]]
    assert all(r["steps"] == C.EPISODE_STEPS for r in result["rollouts"])
    assert result["track"] == "vision" and result["protocol_version"] == PROTOCOL_VERSION
    assert result["fingerprint"] == agent_fingerprint(result["agent"])


def test_the_proprio_track_passes_it_and_says_so_in_every_result(tmp_path, capsys):
    code, err = run_cli(eval_argv(tmp_path, "ProprioSees", "--track", "proprio"), capsys)
    assert code == 0, err
    result = written(tmp_path)
    assert result["summary"]["overall"]["errors"] == 0, result["rollouts"][0].get("error")
    assert result["track"] == "proprio"
    assert "track `proprio`: the policy saw the joint state too" in (tmp_path / "eval.md").read_text()
    vision = plugin_spec(f"{PLUGINS}:ProprioSees", {}, "vision")
    assert agent_fingerprint(vision) != result["fingerprint"]  # another cache entry, never shared
    assert PluginAgent(vision).track == "vision"


@pytest.mark.parametrize("name, message", [
    ("WrongShape", "step 0: act() returned an action of shape (4,); return 5 finite floats"),
    ("NaNAtStep2", "step 2: act() returned a non-finite action [nan, "),
    ("RaisesOnLidOpening", "step 3: act() raised ZeroDivisionError: division by zero (at plugins.py:"),
    ("RaisesInReset", "raised RuntimeError: no camera calibration (at plugins.py:"),
])
def test_a_bad_action_or_an_exception_is_an_error_rollout_and_the_run_goes_on(name, message, tmp_path, capsys):
    code, err = run_cli(eval_argv(tmp_path, name, tasks=("lid_opening", "ball_transport")), capsys)
    result = written(tmp_path)  # the run finished: its summary is written
    failed = [r for r in result["rollouts"] if "error" in r]
    assert code == (1 if len(failed) == 2 else 0), err  # non-zero when the policy never ran an episode
    assert len(failed) == result["summary"]["overall"]["errors"] >= 1
    assert all(message in r["error"] and not r["success"] for r in failed)
    assert message in err and f"{len(failed)} of 2 rollouts ended in a policy error" in err
    assert f"{len(failed)} of 2 rollouts ended in a policy error" in (tmp_path / "eval.md").read_text()
    if name == "RaisesOnLidOpening":  # the other task's rollout ran to its end
        (ok,) = [r for r in result["rollouts"] if "error" not in r]
        assert ok["task"] == "ball_transport" and ok["steps"] == C.EPISODE_STEPS
        assert failed[0]["steps"] == 3  # the steps before the one that raised


def test_an_error_rollout_is_cached_like_any_other(tmp_path, capsys, monkeypatch):
    assert run_cli(eval_argv(tmp_path, "WrongShape"), capsys)[0] == 1  # its only rollout errored

    def must_not_run(*a, **k):
        raise AssertionError("a cached rollout ran again")

    monkeypatch.setattr(rollout, "run_rollout", must_not_run)
    assert run_cli(eval_argv(tmp_path, "WrongShape"), capsys)[0] == 1
    assert written(tmp_path)["summary"]["overall"]["errors"] == 1


@pytest.mark.parametrize("target, extra, phrase", [
    ("NoAct", (), "NoAct has no act() method; a plug-in policy defines reset(task) and act(observation)"),
    ("ResetTakesNothing", (), "ResetTakesNothing.reset(self) cannot be called as reset(task)"),
    ("NeedsModel", (), "NeedsModel(model) cannot be built with the arguments (none); give its arguments "
                       "as --policy-arg KEY=VALUE"),
    ("Hold", ("--policy-arg", "speed=2"), "Hold(offset=0.0, label='') cannot be built with the "
                                          "arguments speed"),
    ("Missing", (), "has no 'Missing' (classes defined there: BrokenInit, Chatty, ExitsAtStep1, "
                    "HardExitsAtStep1, Hold, HugeAction"),
    ("not_a_class", (), "is a function, not a class"),
    ("BrokenInit", (), "BrokenInit() raised RuntimeError: weights missing (at plugins.py:"),
    ("Hold", ("--policy-arg", "offset"), "--policy-arg takes KEY=VALUE (e.g. data=data/kitchen), got 'offset'"),
])
def test_a_plugin_that_cannot_load_is_one_error_line_before_any_rollout(target, extra, phrase, tmp_path, capsys,
                                                                        monkeypatch):
    monkeypatch.setattr(rollout, "run_rollout", lambda *a, **k: pytest.fail("a rollout ran"))
    code, err = run_cli(eval_argv(tmp_path, target, *extra), capsys)
    assert code == 2
    last = err.splitlines()[-1]  # after the progress bar, where the constructor ran in the rollout worker
    assert last.startswith("mgu eval: error: ") and phrase in last and "Traceback" not in err
    assert not (tmp_path / "eval.json").exists()


@pytest.mark.parametrize("policy, phrase", [
    ("examples/no_such_file.py:Policy", "no plug-in file examples/no_such_file.py"),
    ("no_such_package.policies:Policy", "cannot import no_such_package.policies (No module named 'no_such_package'); "
                                        "install it into this venv, put its folder on PYTHONPATH, or name its file"),
    ("examples/mean_replay.py", "--policy takes MODULE:CLASS or FILE.py:CLASS"),
])
def test_an_unknown_module_or_file_says_how_to_name_one(policy, phrase, tmp_path, capsys):
    argv = eval_argv(tmp_path, "Hold")
    argv[argv.index("--policy") + 1] = policy
    code, err = run_cli(argv, capsys)
    assert code == 2 and phrase in err


def test_track_and_policy_args_need_a_policy(tmp_path, capsys):
    code, err = run_cli(["eval", "--random", "--track", "proprio", "--out", str(tmp_path / "r.json")], capsys)
    assert code == 2 and "--policy-arg and --track go with --policy" in err


def test_policy_args_reach_the_constructor_as_json_values(tmp_path, capsys):
    from benchmarks.cli.main import _agent_spec, parse_args

    spec = _agent_spec(parse_args(eval_argv(tmp_path, "Hold", "--policy-arg", "offset=0.25",
                                            "--policy-arg", "label=left arm")))
    policy = PluginAgent(spec).policy
    assert (policy.offset, policy.label) == (0.25, "left arm")


def test_a_module_path_loads_the_same_class_as_its_file():
    by_module = PluginAgent(plugin_spec("tests.benchmarks.plugins:Hold", {}, "vision")).policy
    by_file = PluginAgent(plugin_spec(f"{PLUGINS}:Hold", {}, "vision")).policy
    assert type(by_module).__name__ == type(by_file).__name__ == "Hold"
    assert type(by_module).act.__code__.co_filename == type(by_file).act.__code__.co_filename


def test_the_fingerprint_follows_the_plugin_source_and_the_files_it_is_given(tmp_path):
    source = tmp_path / "my_policy.py"
    shutil.copy(PLUGINS, source)
    weights = tmp_path / "weights.bin"
    weights.write_bytes(b"1")
    spec = plugin_spec(f"{source}:Hold", {"label": str(weights)}, "vision")
    before = agent_fingerprint(spec)
    assert agent_fingerprint(spec) == before
    weights.write_bytes(b"2")
    assert agent_fingerprint(spec) != before
    after_weights = agent_fingerprint(spec)
    source.write_text(source.read_text() + "\n# edited\n")
    assert agent_fingerprint(spec) != after_weights
    assert agent_fingerprint(plugin_spec(f"{source}:Hold", {"offset": 0.1}, "vision")) != agent_fingerprint(
        plugin_spec(f"{source}:Hold", {"offset": 0.2}, "vision"))


def test_rollouts_of_a_plugin_use_the_evaluation_seeds(tmp_path, capsys):
    assert run_cli(eval_argv(tmp_path, "Hold", rollouts=2), capsys)[0] == 0
    assert [r["seed"] for r in written(tmp_path)["rollouts"]] == EVALUATION.seeds("ball_transport", 2)


def test_a_plugin_file_whose_import_fails_says_what_is_missing(tmp_path, capsys):
    source = tmp_path / "needs_lib.py"
    source.write_text("import no_such_library_here\n\n\nclass Policy:\n    pass\n")
    argv = eval_argv(tmp_path, "Hold")
    argv[argv.index("--policy") + 1] = f"{source}:Policy"
    code, err = run_cli(argv, capsys)
    assert code == 2
    assert "raised ModuleNotFoundError: No module named 'no_such_library_here' (at needs_lib.py:1)" in err
    assert "install what it needs into this venv" in err


def test_a_progress_bar_names_a_plugin_by_its_class_and_track_not_its_json():
    spec = plugin_spec("examples/mean_replay.py:MeanReplay", {"data": "data/noisy"}, "vision")
    assert spec_label(spec) == "MeanReplay (vision)"
    assert spec_label("expert") == "expert"


@pytest.mark.parametrize("name, extra, message", [
    ("ExitsAtStep1", (), "step 1: act() raised SystemExit: 3"),
    ("HardExitsAtStep1", (), "step 1: act() raised ProcessExit: os._exit(3)"),
    ("HugeAction", (), "step 0: act() returned a non-finite action [1e+300, "),
    ("SlowAtStep2", ("--step-timeout", "0.5"), "step 2: act() ran past the 0.5 s limit per step"),
])
def test_a_plugin_that_exits_overflows_or_hangs_is_an_error_rollout(name, extra, message, tmp_path, capsys):
    code, err = run_cli(eval_argv(tmp_path, name, *extra, tasks=("lid_opening", "ball_transport")), capsys)
    result = written(tmp_path)
    assert result["summary"]["overall"]["n"] == 2  # both rollouts ran: the evaluation went on
    assert all(message in r["error"] for r in result["rollouts"]), [r.get("error") for r in result["rollouts"]]
    assert code == 1 and "every one of the 2 rollouts ended in a policy error" in err


def test_what_a_plugin_prints_goes_to_stderr_not_into_the_results(tmp_path, capsys):
    from benchmarks.cli.main import main

    code = main(eval_argv(tmp_path, "Chatty"))
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "CHATTY" in captured.err and "CHATTY" not in captured.out and "| overall |" in captured.out


def test_the_cache_key_covers_a_helper_module_beside_the_plugin_file(tmp_path):
    from benchmarks.protocol.plugin import plugin_identity

    (tmp_path / "helper.py").write_text("GAIN = 1.0\n")
    (tmp_path / "mine.py").write_text("from helper import GAIN\n\nclass P:\n    pass\n")
    (tmp_path / "big.bin").write_bytes(b"not python")
    spec = plugin_spec(f"{tmp_path / 'mine.py'}:P", {}, "vision")
    before = plugin_identity(spec)
    (tmp_path / "big.bin").write_bytes(b"other bytes")
    assert plugin_identity(spec) == before  # only the modules count, not whatever else lies there
    (tmp_path / "helper.py").write_text("GAIN = 2.0\n")
    assert plugin_identity(spec) != before


def test_a_plugin_whose_worker_process_dies_is_an_error_rollout_not_a_hang(tmp_path, capsys):
    """In a pool of 2 the lid tasks' worker kills itself at step 2: those rollouts are errors naming
    the step, the other task's rollouts score, and the evaluation ends."""
    argv = eval_argv(tmp_path, "KillsItselfAtStep2OnLids", tasks=("lid_opening", "ball_transport"), rollouts=2)
    argv[argv.index("--workers") + 1] = "2"
    code, err = run_cli(argv, capsys)
    rollouts = written(tmp_path)["rollouts"]
    assert code == 0 and len(rollouts) == 4
    lids = [r for r in rollouts if r["task"] == "lid_opening"]
    assert all("the plug-in's process died at step 2" in r["error"] for r in lids), lids
    assert not any("error" in r for r in rollouts if r["task"] == "ball_transport")
