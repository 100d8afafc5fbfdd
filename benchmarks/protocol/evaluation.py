"""`mgu eval`: one agent's rollouts, written as JSON and Markdown with the protocol's labels."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from benchmarks.protocol.labels import result_labels
from benchmarks.protocol.rollout import evaluate
from benchmarks.protocol.rules import TRACK_NOTES
from benchmarks.protocol.stats import summarise
from kitchen_sim import seeds
from kitchen_sim.dataset import atomic_write_text
from kitchen_sim.lock import exclusive

BULKY = ("actions", "latents", "gates")  # kept in the rollout cache, left out of the results file
ERRORS_SHOWN = 3  # distinct policy-error messages printed


def run_eval(args: argparse.Namespace, spec: str, tasks: list[str]) -> int:
    """Roll out `spec` as `mgu eval`'s arguments say; write `--out` (JSON) and its `.md`.

    The JSON holds the command, the agent spec, the protocol version, the track, the agent's
    fingerprint, its image scale where it is not the benchmark's, the summary (errors counted) and
    every rollout; rollouts that ended in a policy error are also reported on stderr. Returns 0:
    errors are failures of the policy, not of the run; 1 when every rollout ended in one (a policy
    that never runs is not a score).
    """
    out = Path(args.out)
    with exclusive(out.with_name(out.name + ".lock"), f"mgu eval --out {out}"):
        results = evaluate(spec, tasks, args.rollouts, [args.condition], workers=args.workers, cache=args.cache,
                           seed_range=args.seed_range, protocol=args.protocol)
    summary = summarise(results)
    labels = result_labels(spec, args.protocol)
    slim = [{k: v for k, v in r.items() if k not in BULKY} for r in results]
    atomic_write_text(out, json.dumps({"command": args.command_line, "agent": spec, **labels, "summary": summary,
                               "rollouts": slim}))
    lines = [f"# Evaluation of `{spec}`\n", f"Command: `{args.command_line}`\n",
             f"Protocol {labels['protocol_version']} (docs/benchmark_protocol.md), track `{labels['track']}`: "
             f"{TRACK_NOTES[labels['track']]}. Fingerprint `{labels['fingerprint']}`.\n",
             *([f"Images at {labels['image_scale']:g} times the benchmark's size (`mgu demos --image-scale`): "
                "compare only with results at the same size; Table I's are at 1.\n"] if "image_scale" in labels else []),
             f"Condition `{args.condition}`; " + seeds.seed_range(args.seed_range).help + "\n",
             "| task | success | rate | Wilson 95 % |", "|---|---|---|---|"]
    table_start = len(lines) - 2
    for task, s in [*summary["tasks"].items(), ("overall", summary["overall"])]:
        lo, hi = s["wilson95"]
        lines.append(f"| {task} | {s['k']}/{s['n']} | {100 * s['rate']:.1f} % | [{100 * lo:.1f}, {100 * hi:.1f}] |")
    errors = [r for r in results if "error" in r]
    if errors:
        lines.append(f"\n{len(errors)} of {len(results)} rollouts ended in a policy error (counted as failures); "
                     f"each rollout's `error` is in {out.name}.")
    atomic_write_text(out.with_suffix(".md"), "\n".join(lines) + "\n")
    print("\n".join(lines[table_start:]))
    if errors:
        report_errors(errors, len(results), out)
    if results and len(errors) == len(results):
        print(f"mgu eval: every one of the {len(results)} rollouts ended in a policy error; the policy never "
              "ran a whole episode (see the messages above)", file=sys.stderr)
        return 1
    return 0


def report_errors(errors: list[dict], total: int, out: Path) -> None:
    """The policy errors on stderr: how many, and the first few distinct messages with a rollout of each."""
    first: dict[str, dict] = {}
    for r in errors:
        first.setdefault(r["error"], r)
    print(f"mgu eval: {len(errors)} of {total} rollouts ended in a policy error and count as failures (every one "
          f"is in {out}); fix the policy and run again (a changed plug-in is rolled out afresh):", file=sys.stderr)
    for message, r in list(first.items())[:ERRORS_SHOWN]:
        print(f"  {r['task']} seed {r['seed']}: {message}", file=sys.stderr)
    if len(first) > ERRORS_SHOWN:
        print(f"  ... and {len(first) - ERRORS_SHOWN} other message(s)", file=sys.stderr)
