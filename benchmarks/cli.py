"""The `mgu` command: demos, training, evaluation, tables, videos, plots, export, speed."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

from kitchen_sim import render  # noqa: F401  (chooses MUJOCO_GL before anything imports mujoco)

# isort: split

from kitchen_sim import constants as C

SEED_NOTES = {"evaluation": "evaluation seeds from 1,000,000 (never used for demos or tuning).",
              "tuning": "tuning seeds 2,000,000 + 10,000 k + 1,000 + i for task k (for choosing "
                        "hyperparameters; not results)."}
VARIANTS = ("proposed", "act", "concat_kl", "uniform_kl", "mgu_recon", "mgu_kl_recon", "mgu_only")


_ARGV: list[str] = sys.argv[1:]  # set by main(): the arguments of this invocation


def _command() -> str:
    return "mgu " + " ".join(shlex.quote(a) for a in _ARGV)


def _write_config(path: Path, args: argparse.Namespace) -> None:
    """The subcommand's arguments as JSON beside its output."""
    path.parent.mkdir(parents=True, exist_ok=True)
    body = {k: v for k, v in vars(args).items() if k != "func"}
    path.write_text(json.dumps({"command": _command(), "args": body, "time": time.strftime("%Y-%m-%dT%H:%M:%S")},
                               indent=1, default=str))  # default: paths, also inside lists


def _tasks(value: list[str] | None) -> list[str]:
    tasks = value or list(C.TASK_NAMES)
    for t in tasks:
        if t not in C.TASK_NAMES:
            raise SystemExit(f"mgu: unknown task {t!r}; valid tasks: {', '.join(C.TASK_NAMES)}")
    return tasks


def _overrides(pairs: list[str] | None) -> dict:
    """`["chunk_size=20", "lr=3e-4"]` -> {"chunk_size": 20, "lr": 0.0003} (JSON values, else text)."""
    fields = {}
    for pair in pairs or []:
        name, sep, text = pair.partition("=")
        if not sep or not name or not text:
            raise ValueError(f"--set takes FIELD=VALUE (e.g. chunk_size=20), got {pair!r}")
        if name in fields:
            raise ValueError(f"--set {name} given twice; give each field once")
        try:
            fields[name] = json.loads(text)
        except json.JSONDecodeError:
            fields[name] = text
    return fields


# ---------------------------------------------------------------------------- subcommands
def cmd_doctor(args) -> int:
    from benchmarks.doctor import run_doctor

    return run_doctor()


def cmd_demos(args) -> int:
    from kitchen_sim.generate import generate

    t = time.perf_counter()
    summary = generate(args.out, per_task=args.per_task, val_per_task=args.val_per_task,
                       tasks=_tasks(args.tasks), workers=args.workers)
    summary["seconds"] = round(time.perf_counter() - t, 1)
    _write_config(Path(args.out) / "demos_config.json", args)
    print(json.dumps(summary))
    return 0


def cmd_validate(args) -> int:
    from kitchen_sim.dataset import read_manifest, validate

    bad = validate(args.dir)
    n = len(read_manifest(args.dir)["episodes"])
    for name, problems in sorted(bad.items()):
        for p in problems:
            print(f"BAD {name}: {p}")
    print(f"{n - len([b for b in bad if 'extra' not in bad[b][0]])}/{n} episodes sound"
          + (f", {len(bad)} problem file(s)" if bad else ""))
    return 1 if bad else 0


def cmd_train(args) -> int:
    from benchmarks.table import finished_run, train_row

    overrides = _overrides(args.set)
    done = finished_run(Path(args.out))
    if done is None or (args.epochs is not None and done.get("epochs") != args.epochs):
        _write_config(Path(args.out) / "train_command.json", args)  # a reused run keeps its record
    run = train_row(args.data, args.variant, Path(args.out), args.epochs, args.seed, args.device,
                    args.selection_rollouts, args.eval_every, overrides=overrides)
    print((run / "summary.json").read_text())
    return 0


def cmd_eval(args) -> int:
    from benchmarks.rollout import evaluate
    from benchmarks.stats import summarise

    spec = _agent_spec(args)
    results = evaluate(spec, _tasks(args.tasks), args.rollouts, [args.condition], workers=args.workers,
                       cache=args.cache, seed_range=args.seed_range)
    summary = summarise(results)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    slim = [{k: v for k, v in r.items() if k not in ("actions", "latents", "gates")} for r in results]
    out.write_text(json.dumps({"command": _command(), "agent": spec, "summary": summary, "rollouts": slim}))
    _write_config(out.with_name(out.stem + "_config.json"), args)
    lines = [f"# Evaluation of `{spec}`\n", f"Command: `{_command()}`\n",
             f"Condition `{args.condition}`; " + SEED_NOTES[args.seed_range] + "\n",
             "| task | success | rate | Wilson 95 % |", "|---|---|---|---|"]
    for task, s in [*summary["tasks"].items(), ("overall", summary["overall"])]:
        lo, hi = s["wilson95"]
        lines.append(f"| {task} | {s['k']}/{s['n']} | {100 * s['rate']:.1f} % | [{100 * lo:.1f}, {100 * hi:.1f}] |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[3:]))
    return 0


def _agent_spec(args) -> str:
    chosen = [x for x in (args.checkpoint, args.exported, args.expert, args.random) if x]
    if len(chosen) != 1:
        raise SystemExit("mgu eval: give exactly one of --checkpoint RUN, --exported EXPORT, --expert, --random")
    if args.checkpoint:
        return f"run:{args.checkpoint}"
    if args.exported:
        return f"export:{args.exported}"
    return "expert" if args.expert else "random"


def _beside(out: Path, label: str) -> Path:
    """`results/table1` -> `results/table1_<label>.json`: where a command's arguments go."""
    out = Path(out)
    return out.with_name(f"{out.stem if out.suffix else out.name}_{label}.json")


def cmd_table(args) -> int:
    from benchmarks.table_run import run_table

    _write_config(_beside(args.out, "config"), args)
    return run_table(args, _command())


def cmd_occlusion(args) -> int:
    from benchmarks.occlusion import run_occlusion

    _write_config(_beside(args.out, "config"), args)
    return run_occlusion(args, _command())


def cmd_video(args) -> int:
    from benchmarks import videos

    if args.episode:
        path = videos.episode_video(args.episode, args.out)
    else:
        if not (args.checkpoint and args.task):
            raise SystemExit("mgu video: give --episode FILE, or --checkpoint RUN --task T [--seed S]")
        from benchmarks.rollout_video import rollout_video

        path = rollout_video(args.checkpoint, args.task, args.seed, args.out, condition=args.condition)
    _write_config(_beside(args.out, "config"), args)
    print(f"wrote {path}")
    return 0


def cmd_plots(args) -> int:
    from benchmarks.plots import run_plots

    _write_config(Path(args.out) / "plots_config.json", args)
    return run_plots(args)


def cmd_export(args) -> int:
    from benchmarks.agents import checkpoint_dir
    from mgu_policy.export import export

    out = export(checkpoint_dir(Path(args.checkpoint)), args.out)
    _write_config(_beside(args.out, "export_config"), args)  # beside: the export folder is checksummed
    print(f"wrote {out}")
    return 0


def cmd_perf(args) -> int:
    from benchmarks.perf import run_perf

    _write_config(_beside(args.out, "config"), args)
    return run_perf(args)


# ---------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mgu", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("doctor", help="check headless rendering (backend, GL renderer, ms per render)")
    s.set_defaults(func=cmd_doctor)

    s = sub.add_parser("demos", help="generate expert demonstrations (resumable)")
    s.add_argument("--out", type=Path, required=True, help="dataset folder")
    s.add_argument("--per-task", type=int, default=36, help="episodes per task (default 36)")
    s.add_argument("--val-per-task", type=int, default=4, help="of which validation (default 4)")
    s.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    s.add_argument("--tasks", nargs="+", help=f"subset of {', '.join(C.TASK_NAMES)}")
    s.set_defaults(func=cmd_demos)

    s = sub.add_parser("validate", help="check every episode file against the manifest")
    s.add_argument("dir", type=Path)
    s.set_defaults(func=cmd_validate)

    s = sub.add_parser("train", help="train one Table I row (resumes RUN/training_state)")
    s.add_argument("--data", type=Path, required=True)
    s.add_argument("--variant", required=True, choices=VARIANTS)
    s.add_argument("--out", type=Path, required=True, help="run folder")
    s.add_argument("--epochs", type=int, help="default: the variant's config")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--device", default="cpu", help="cpu (default) or cuda")
    s.add_argument("--selection-rollouts", type=int, default=2,
                   help="closed-loop rollouts per task (selection seeds) to pick the best checkpoint; 0 = by val loss")
    s.add_argument("--eval-every", type=int, default=25, help="epochs between closed-loop checks")
    s.add_argument("--set", action="append", metavar="FIELD=VALUE",
                   help="change a config field, e.g. --set chunk_size=20 (repeatable; JSON values)")
    s.set_defaults(func=cmd_train)

    s = sub.add_parser("eval", help="roll out a policy on the evaluation (or tuning) seeds")
    s.add_argument("--checkpoint", type=Path, help="run folder (uses RUN/best)")
    s.add_argument("--exported", type=Path, help="folder written by `mgu export` (torch-free runtime)")
    s.add_argument("--expert", action="store_true", help="the scripted expert (privileged yardstick)")
    s.add_argument("--random", action="store_true", help="uniformly random actions")
    s.add_argument("--rollouts", type=int, default=10, help="per task (default 10)")
    s.add_argument("--tasks", nargs="+")
    s.add_argument("--condition", default="none", help="observation condition (see `mgu occlusion --help`)")
    s.add_argument("--workers", type=int, default=2)
    s.add_argument("--cache", type=Path, default=Path("runs/rollout_cache"))
    s.add_argument("--seed-range", choices=tuple(SEED_NOTES), default="evaluation",
                   help="evaluation seeds (reported results, default) or tuning seeds (choosing hyperparameters)")
    s.add_argument("--out", type=Path, required=True, help="results JSON")
    s.set_defaults(func=cmd_eval)

    s = sub.add_parser("table", help="train + evaluate the Table I rows, write results/table1.{md,csv,json}")
    s.add_argument("--data", type=Path, required=True)
    s.add_argument("--out", type=Path, default=Path("results/table1"), help="output prefix")
    s.add_argument("--runs", type=Path, default=Path("runs/table1"), help="where the trained models live")
    s.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    s.add_argument("--rollouts", type=int, default=10, help="per task per model (default 10)")
    s.add_argument("--train-seeds", type=int, default=1)
    s.add_argument("--epochs", type=int, help="override the epochs of every MGU-family row")
    s.add_argument("--act-epochs", type=int, help="override the epochs of the act row (default: --epochs)")
    s.add_argument("--selection-rollouts", type=int, default=2)
    s.add_argument("--eval-every", type=int, default=25)
    s.add_argument("--workers", type=int, default=2)
    s.add_argument("--device", default="cpu")
    s.add_argument("--cache", type=Path, default=Path("runs/rollout_cache"))
    s.set_defaults(func=cmd_table)

    s = sub.add_parser("occlusion", help="evaluate trained rows under blanked/occluded/noisy cameras")
    s.add_argument("--runs", type=Path, default=Path("runs/table1"))
    s.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    s.add_argument("--conditions", nargs="+", help="default: all (see benchmarks/conditions.py)")
    s.add_argument("--rollouts", type=int, default=4, help="per task per condition")
    s.add_argument("--workers", type=int, default=2)
    s.add_argument("--cache", type=Path, default=Path("runs/rollout_cache"))
    s.add_argument("--out", type=Path, default=Path("results/occlusion"))
    s.set_defaults(func=cmd_occlusion)

    s = sub.add_parser("video", help="video of a demo episode or of a policy rollout")
    s.add_argument("--episode", type=Path, help="an episode .hdf5 file")
    s.add_argument("--checkpoint", type=Path, help="run folder")
    s.add_argument("--task", choices=C.TASK_NAMES)
    s.add_argument("--seed", type=int, default=1_000_000)
    s.add_argument("--condition", default="none")
    s.add_argument("--out", type=Path, required=True, help=".mp4 or .gif")
    s.set_defaults(func=cmd_video)

    s = sub.add_parser("plots", help="Fig. 4 (gate weights over time) and Fig. 5 (PCA of latents)")
    s.add_argument("--runs", type=Path, default=Path("runs/table1"))
    s.add_argument("--task", default="lid_opening", choices=C.TASK_NAMES)
    s.add_argument("--seed", type=int, default=1_000_000)
    s.add_argument("--out", type=Path, default=Path("results/figures"))
    s.set_defaults(func=cmd_plots)

    s = sub.add_parser("export", help="export a trained policy for the real robot (ONNX + deploy.json)")
    s.add_argument("--checkpoint", type=Path, required=True)
    s.add_argument("--out", type=Path, required=True)
    s.set_defaults(func=cmd_export)

    s = sub.add_parser("perf", help="speed figures (simulator, rendering, policies) to JSON")
    s.add_argument("--out", type=Path, default=Path("benchmarks/results/perf.json"))
    s.add_argument("--what", nargs="+", default=["env", "policy"], choices=["env", "policy", "demos"])
    s.add_argument("--export", nargs="+", type=Path, default=[], help="export folders: time the torch-free runtime")
    s.set_defaults(func=cmd_perf)
    return p


def main(argv: list[str] | None = None) -> int:
    global _ARGV
    _ARGV = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(_ARGV)
    try:
        return int(args.func(args) or 0)
    except (FileNotFoundError, ValueError) as exc:
        print(f"mgu {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mgu {args.command}: interrupted; run the same command again to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
