"""The `mgu` command: one subcommand per job (demos to export; `mgu --help` lists them), bad input as a one-line error."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
import traceback
from pathlib import Path

from kitchen_sim import render  # noqa: F401  (chooses MUJOCO_GL before anything imports mujoco)

# isort: split

from benchmarks.cli.args import (  # noqa: F401  (int_in: for the tests too)
    MAX_SEED,
    MAX_WORKERS,
    PROTOCOL_HELP,
    check_overrides,
    dask_arg,
    device_arg,
    file_arg,
    float_in,
    folder_arg,
    grasp_miss_rate,
    image_scale,
    int_in,
    key_values,
    layout_spread,
    named_values,
    noise_corr,
    noise_std,
    nonneg_int,
    positive_int,
    protocol_arg,
    seed_int,
    workers_int,
)
from benchmarks.cli.common import NOT_OPTIONS, beside, command_line, write_config  # noqa: F401  (tests)
from benchmarks.cli.convert import add_convert
from benchmarks.cli.errors import close_progress_bars, expected_errors, problem
from benchmarks.cli.plugin import add_policy_options, eval_plugin_spec
from benchmarks.cli.rerender import add_rerender
from benchmarks.cli.robustness import add_robustness
from benchmarks.cli.table import add_table
from benchmarks.cli.vocabulary import add_old_option, add_old_positional
from benchmarks.cli.vocabulary import parse as parse_old_or_new
from benchmarks.protocol.conditions import condition_names, visual_condition_names
from kitchen_sim import constants as C
from kitchen_sim import seeds
from mgu_policy.rows import KEEP_RULES, VARIANT_NAMES

VARIANTS = VARIANT_NAMES  # the Table I rows and the extra variants, from the one registry


def _tasks(value: list[str] | None) -> list[str]:
    return value or list(C.TASK_NAMES)  # the parser checked the names


def _overrides(pairs: list[str] | None) -> dict:
    """`["chunk_size=20", "lr=3e-4"]` -> {"chunk_size": 20, "lr": 0.0003} (JSON values, else text;
    named values spelled out by `named_values`)."""
    return named_values(key_values(pairs, "--set", "FIELD=VALUE", "chunk_size=20"))


# ---------------------------------------------------------------------------- subcommands
def cmd_doctor(args) -> int:
    from benchmarks.cli.doctor import run_doctor

    return run_doctor()


def cmd_demos(args) -> int:
    from kitchen_sim.generate import generate

    if args.val_per_task >= args.per_task:
        raise ValueError(f"--val-per-task {args.val_per_task} leaves no training episodes of --per-task "
                         f"{args.per_task}; give a --val-per-task below --per-task")
    t = time.perf_counter()
    summary = generate(args.out, per_task=args.per_task, val_per_task=args.val_per_task,
                       tasks=_tasks(args.tasks), workers=args.workers, noise_std=args.noise,
                       noise_corr_steps=args.noise_corr, layout_spread=args.layout_spread,
                       wait_s=args.wait, image_scale=args.image_scale, grasp_miss_rate=args.grasp_miss,
                       protocol=args.protocol)
    summary["seconds"] = round(time.perf_counter() - t, 1)
    write_config(Path(args.out) / "demos_config.json", args)
    print(json.dumps(summary))
    return 0


def cmd_validate(args) -> int:
    from kitchen_sim.dataset import read_manifest
    from kitchen_sim.validation import kitchen_size_note, validate

    bad = validate(args.data)
    manifest = read_manifest(args.data)
    n = len(manifest["episodes"])
    for name, problems in sorted(bad.items()):
        for p in problems:
            print(f"BAD {name}: {p}")
    print(f"{n - len([b for b in bad if 'extra' not in bad[b][0]])}/{n} episodes sound"
          + (f", {len(bad)} problem file(s)" if bad else ""))
    note = kitchen_size_note(manifest)
    if note:
        print(note)
    return 1 if bad else 0


def cmd_train(args) -> int:
    from benchmarks.study.table import finished_run, train_row
    from kitchen_sim.dataset import check_outside
    from kitchen_sim.validation import validate, validation_refusal

    check_outside(Path(args.out), Path(args.data))
    overrides = _overrides(args.set)
    check_overrides(args.variant, overrides)
    done = finished_run(Path(args.out))
    record = Path(args.out) / "train_command.json"
    new_folder = not Path(args.out).exists()
    if done is None or (args.epochs is not None and done.get("epochs") != args.epochs) or not record.is_file():
        write_config(record, args)  # a reused run keeps its record; one copied from `mgu table` gets this one
    try:
        bad = validate(Path(args.data))  # train what `mgu validate` passes, and nothing else
        if bad:
            raise ValueError(validation_refusal(Path(args.data), bad, "trained"))
        run = train_row(args.data, args.variant, Path(args.out), args.epochs, args.seed, args.device,
                        args.selection_rollouts, args.eval_every, overrides=overrides, keep=args.keep)
    except BaseException:  # a run that never started leaves no folder holding only its command
        if new_folder and {p.name for p in Path(args.out).iterdir()} <= {"train_command.json", ".mgu.lock"}:
            shutil.rmtree(args.out, ignore_errors=True)
        raise
    print((run / "summary.json").read_text())
    return 0


def cmd_eval(args) -> int:
    from benchmarks.cli.plugin import apply_step_timeout
    from benchmarks.protocol.evaluation import run_eval

    spec = _agent_spec(args)
    apply_step_timeout(args)
    code = run_eval(args, spec, _tasks(args.tasks))
    write_config(Path(args.out).with_name(Path(args.out).stem + "_config.json"), args)
    return code


def _agent_spec(args) -> str:
    """The agent of `mgu eval` (the parser lets exactly one of its five options through)."""
    spec = eval_plugin_spec(args)  # None without --policy (which --policy-arg and --track then refuse)
    if spec:
        return spec
    if args.run:
        return f"run:{args.run}"
    if args.exported:
        return f"export:{args.exported}"
    return "expert" if args.expert else "random"


def cmd_video(args) -> int:
    from benchmarks.figures import videos

    if args.episode:
        try:
            path = videos.episode_video(args.episode, args.out)
        except OSError as err:
            if err.errno is not None:  # a file system error, not h5py's unreadable file
                raise
            raise ValueError(f"episode {args.episode} is unreadable: {err}; run `mgu validate` on its "
                             "dataset folder") from err
    else:
        if not (args.run and args.task):
            raise ValueError("give --episode FILE, or --run RUN with --task T [--rollout-seed S]")
        from benchmarks.figures.rollout_video import rollout_video

        path = rollout_video(args.run, args.task, args.rollout_seed, args.out, condition=args.condition)
    write_config(beside(args.out, "config"), args)
    print(f"wrote {path}")
    return 0


def cmd_plots(args) -> int:
    from benchmarks.figures.plots import run_plots

    code = run_plots(args)
    write_config(Path(args.out) / "plots_config.json", args)
    return code


def cmd_report(args) -> int:
    from benchmarks.figures.training_curves import run_report

    out = args.out or Path(args.run) / "report.png"
    code = run_report(Path(args.run), out)
    write_config(beside(out, "config"), args)
    return code


def cmd_export(args) -> int:
    from benchmarks.protocol.agents import checkpoint_dir
    from benchmarks.protocol.labels import agent_protocol
    from mgu_policy.export.writer import export

    if args.run is None:
        raise ValueError("the following arguments are required: --run (the run folder to export)")
    out = export(checkpoint_dir(Path(args.run)), args.out, protocol=agent_protocol(f"run:{args.run}") or 1)
    write_config(beside(args.out, "export_config"), args)  # beside: the export folder is checksummed
    print(f"wrote {out}")
    return 0


def cmd_perf(args) -> int:
    from benchmarks.perf.speed import run_perf

    code = run_perf(args)
    write_config(beside(args.out, "config"), args)
    return code


# ---------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    # Long on purpose: one flat declaration per subcommand, in `mgu --help`'s order, so each
    # command's options read top to bottom (the larger families live in their own modules).
    p = argparse.ArgumentParser(prog="mgu", description=__doc__,
                                epilog=f"Numbers are checked as they are read: --workers takes 1 to {MAX_WORKERS}, "
                                       "counts of rollouts, epochs and episodes take 1 or more.")
    p.add_argument("--debug", action="store_true",
                   help="show the full traceback of an error instead of its one-line message")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("doctor", help="check headless rendering (backend, GL renderer, ms per render)")
    s.set_defaults(func=cmd_doctor)

    s = sub.add_parser("demos", help="generate expert demonstrations (resumable)")
    s.add_argument("--out", type=folder_arg, required=True, help="dataset folder")
    s.add_argument("--per-task", type=positive_int, default=36, help="episodes per task (default 36)")
    s.add_argument("--val-per-task", type=nonneg_int, default=4, help="of which validation (default 4)")
    s.add_argument("--workers", type=workers_int, default=2, help=f"processes, 1 to {MAX_WORKERS} (default 2)")
    s.add_argument("--tasks", nargs="+", choices=C.TASK_NAMES, metavar="TASK",
                   help=f"subset of {', '.join(C.TASK_NAMES)}")
    s.add_argument("--noise", type=noise_std, default=0.0, metavar="STD",
                   help="recovery demonstrations: Gaussian noise of this std (rad) on the executed arm "
                        "targets, the expert's clean command recorded as the label (default 0: nominal)")
    s.add_argument("--noise-corr", type=noise_corr, default=0.0, metavar="STEPS",
                   help="with --noise: AR(1) noise whose correlation decays by 1/e over STEPS control steps, "
                        "so the arm stays off for a while (default 0: white noise, a new draw every step)")
    s.add_argument("--grasp-miss", type=grasp_miss_rate, default=0.0, metavar="P",
                   help="re-grasp demonstrations: in a fraction P of the episodes the executed first grasp is "
                        "pushed 2.5-4 cm off the object, the expert's clean command recorded as the label, so "
                        "the episode shows the expert re-grasping after a miss (default 0: none)")
    s.add_argument("--wait", type=float_in(0, 86400, " s"), default=0.0, metavar="SECONDS",
                   help="if another run is writing this dataset (its lock), wait up to SECONDS for it to finish "
                        "(then complete what is missing) instead of stopping at once (default 0)")
    s.add_argument("--layout-spread", type=layout_spread, default=1.0, metavar="S",
                   help="record on wider (S > 1) or narrower layouts: the objects' offsets drawn from S times "
                        "the benchmark's +-2.5 cm (0 to 2; default 1, the benchmark's layouts; evaluation always uses 1)")
    s.add_argument("--image-scale", type=image_scale, default=1.0, metavar="K",
                   help="record K times larger images, same field of view (e.g. 1.5: 72x72 and 72x96; default 1, "
                        "the paper's 48x48 and 48x64). An option apart from Table I: a policy trained on such "
                        "data is evaluated at its own image size")
    s.add_argument("--protocol", type=protocol_arg, default=1, help=PROTOCOL_HELP)
    s.set_defaults(func=cmd_demos)

    s = sub.add_parser("validate", help="check every episode file against the manifest")
    s.add_argument("--data", type=Path, help="dataset folder (required)")
    add_old_positional(s, "DATA", "--data", "data", required=True, type=Path)
    s.set_defaults(func=cmd_validate)

    s = sub.add_parser("train", help="train one Table I row (resumes RUN/training_state)")
    s.add_argument("--data", type=Path, required=True)
    s.add_argument("--variant", required=True, choices=VARIANTS)
    s.add_argument("--out", type=folder_arg, required=True, help="run folder")
    s.add_argument("--epochs", type=positive_int, help="default: the variant's config")
    s.add_argument("--seed", type=seed_int, default=0, help=f"0 to {MAX_SEED} (default 0)")
    s.add_argument("--device", type=device_arg, default="cpu", help="cpu (default), cuda or cuda:N")
    # upper bound: see kitchen_sim.seeds
    s.add_argument("--selection-rollouts", type=nonneg_int, default=2,
                   help="closed-loop rollouts per task (selection seeds) to pick the best checkpoint; 0 = by val loss")
    s.add_argument("--eval-every", type=positive_int, default=25, help="epochs between closed-loop checks")
    s.add_argument("--keep", choices=KEEP_RULES, default="final",
                   help="the checkpoint evaluated later (RUN/best): final = the last epoch's weights, the "
                        "decayed schedule's end (default; selection rollouts then only record the curve), "
                        "best = selected by success on the selection rollouts (by val loss with "
                        "--selection-rollouts 0)")
    s.add_argument("--set", action="append", metavar="FIELD=VALUE",
                   help="change a config field, e.g. --set chunk_size=20 (repeatable; JSON values)")
    s.set_defaults(func=cmd_train)

    s = sub.add_parser("eval", help="roll out a policy on the evaluation (or tuning) seeds")
    agent = s.add_mutually_exclusive_group(required=True)
    agent.add_argument("--run", type=Path, help="run folder (uses RUN/best)")
    add_old_option(agent, "--checkpoint", "--run", "run", type=Path)
    agent.add_argument("--exported", type=Path, help="folder written by `mgu export` (torch-free runtime)")
    agent.add_argument("--expert", action="store_true", help="the scripted expert (privileged yardstick)")
    agent.add_argument("--random", action="store_true", help="uniformly random actions")
    add_policy_options(s, agent)
    # upper bound: see kitchen_sim.seeds
    s.add_argument("--rollouts", type=positive_int, default=10, help="per task (default 10)")
    s.add_argument("--tasks", nargs="+", choices=C.TASK_NAMES, metavar="TASK",
                   help=f"subset of {', '.join(C.TASK_NAMES)}")
    s.add_argument("--condition", default="none", choices=condition_names() + visual_condition_names(), metavar="NAME",
                   help=f"observation condition: {', '.join(condition_names())}, or a visual one of `mgu robustness` "
                        f"({', '.join(visual_condition_names())}; default none)")
    s.add_argument("--workers", type=workers_int, default=2, help=f"processes, 1 to {MAX_WORKERS} (default 2)")
    s.add_argument("--cache", type=folder_arg, default=Path("runs/rollout_cache"))
    s.add_argument("--seed-range", choices=seeds.ROLLOUT_RANGES, default="evaluation",
                   help="evaluation seeds (reported results, default) or tuning seeds (choosing hyperparameters)")
    s.add_argument("--protocol", type=protocol_arg, default=1, help=PROTOCOL_HELP)
    s.add_argument("--out", type=file_arg, required=True, help="results JSON")
    s.set_defaults(func=cmd_eval)

    add_table(sub)  # mgu table, mgu occlusion (benchmarks/cli/table.py)

    s = sub.add_parser("video", help="video of a demo episode or of a policy rollout")
    s.add_argument("--episode", type=Path, help="an episode .hdf5 file")
    s.add_argument("--run", type=Path, help="run folder")
    add_old_option(s, "--checkpoint", "--run", "run", type=Path)
    s.add_argument("--task", choices=C.TASK_NAMES)
    s.add_argument("--rollout-seed", type=nonneg_int, default=1_000_000, help="environment seed (default 1000000)")
    add_old_option(s, "--seed", "--rollout-seed", "rollout_seed", type=nonneg_int)
    s.add_argument("--condition", default="none", choices=condition_names() + visual_condition_names(), metavar="NAME",
                   help="observation condition (see `mgu eval --help`; default none)")
    s.add_argument("--out", type=file_arg, required=True, help=".mp4 or .gif")
    s.set_defaults(func=cmd_video)

    s = sub.add_parser("plots", help="Fig. 4 (gate weights over time) and Fig. 5 (PCA of latents)")
    s.add_argument("--runs", type=Path, default=Path("runs/table1"))
    s.add_argument("--task", default="lid_opening", choices=C.TASK_NAMES)
    s.add_argument("--rollout-seed", type=nonneg_int, default=1_000_000, help="environment seed (default 1000000)")
    add_old_option(s, "--seed", "--rollout-seed", "rollout_seed", type=nonneg_int)
    s.add_argument("--out", type=folder_arg, default=Path("results/figures"))
    s.set_defaults(func=cmd_plots)

    s = sub.add_parser("report", help="training curves of one run (KL, gradient norms, view variance, joint RMSE)")
    s.add_argument("--run", type=Path, required=True, help="run folder (holds metrics.jsonl)")
    s.add_argument("--out", type=file_arg, help="figure file, .png or .pdf (default RUN/report.png)")
    s.set_defaults(func=cmd_report)

    s = sub.add_parser("export", help="export a trained policy for the real robot (ONNX + deploy.json)")
    s.add_argument("--run", type=Path, help="run folder (exports RUN/best; required)")
    add_old_option(s, "--checkpoint", "--run", "run", type=Path)
    s.add_argument("--out", type=folder_arg, required=True, help="export folder")
    s.set_defaults(func=cmd_export)

    s = sub.add_parser("perf", help="speed figures (simulator, rendering, policies) to JSON")
    s.add_argument("--out", type=file_arg, default=Path("results/speed/perf.json"))
    s.add_argument("--what", nargs="+", default=["env", "policy"], choices=["env", "policy", "demos"])
    s.add_argument("--exported", nargs="+", type=Path, default=[], help="export folders: time the torch-free runtime")
    add_old_option(s, "--export", "--exported", "exported", nargs="+", type=Path)
    s.set_defaults(func=cmd_perf)

    add_convert(sub)  # mgu convert DATA --to lerobot OUT (benchmarks/cli/convert.py)
    add_rerender(sub)  # mgu rerender DATA --out DATA2 (benchmarks/cli/rerender.py)
    add_robustness(sub)  # mgu robustness --runs RUNS --out PREFIX (benchmarks/cli/robustness.py)
    return p


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The parsed `argv`, with `command_line` (not an option: the invocation, for the records)."""
    args = parse_old_or_new(build_parser(), argv)
    args.command_line = command_line(argv)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        again = ("nothing was written; run the same command again to convert from the start"
                 if args.command == "convert" else "run the same command again to resume")
        print(f"mgu {args.command}: interrupted; {again}", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug:
            raise
        close_progress_bars()
        if not isinstance(exc, expected_errors()):
            traceback.print_exc()
            print(f"mgu {args.command}: internal error ({type(exc).__name__}): a bug, not a problem with "
                  "the input; please report it with the traceback above (`mgu --debug ...` re-raises it)",
                  file=sys.stderr)
            return 1
        print(f"mgu {args.command}: error: {problem(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
