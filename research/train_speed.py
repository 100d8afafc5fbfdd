"""Training throughput (sequences/s) of `proposed` and `act`, this tree against another commit.

    python -m research.train_speed --against 964444c --out results/speed/train_speed.json

Each measurement runs in a fresh process whose `mgu_policy` comes from the tree being timed (a
`git worktree` of the other commit, made in a temporary folder and removed afterwards), on
synthetic batches of the real shapes: 20 sequences x 60 steps x 3 views, uint8 images, the
variant's own augmentation, forward, backward and an AdamW step. Trees are timed alternately,
`--repeats` times each, and the best is reported (other processes only ever slow a step down),
so a noisy neighbour affects both alike; run it on an otherwise idle machine.
This file is also the worker (`--worker`): it imports nothing of the project at module level.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHAPES = {"top": (48, 48), "side": (48, 64), "hand": (48, 64)}


def timed_steps(variant: str, threads: int, warmup: int, steps: int, overrides: dict) -> dict:
    """Time `steps` optimiser steps (after `warmup`) with the `mgu_policy` on sys.path.

    Returns the fastest step's seconds and its sequences per second.
    """
    import torch

    from mgu_policy.training.augment import AugmentParams, augment_batch
    from mgu_policy.variants import build_policy, make_config

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    config = make_config(variant, **overrides)
    policy = build_policy(config)
    policy.train()
    optimizer = torch.optim.AdamW(policy.parameters(), lr=1e-4)
    gen = torch.Generator().manual_seed(0)
    b, t = config.batch_size, 60
    batch = {"images": {c: torch.randint(0, 256, (b, t, h, w, 3), dtype=torch.uint8, generator=gen)
                        for c, (h, w) in SHAPES.items()},
             "task": torch.randint(0, 5, (b,), generator=gen), "action": torch.randn(b, t, 5, generator=gen),
             "mask": torch.ones(b, t, dtype=torch.bool)}
    aug = AugmentParams.from_config(config)
    times = []
    for i in range(warmup + steps):
        start = time.perf_counter()
        loss, _ = policy(augment_batch(batch, aug, gen))
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        if i >= warmup:
            times.append(time.perf_counter() - start)
    step = min(times)  # the least disturbed step: other processes only ever slow a step down
    return {"seconds_per_step": step, "sequences_per_second": b / step}


def _measure(tree: Path, variant: str, threads: int, warmup: int, steps: int, overrides: dict) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS=str(threads))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--variant", variant, "--threads", str(threads),
           "--warmup", str(warmup), "--steps", str(steps), "--set", json.dumps(overrides)]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tree)
    if done.returncode != 0:
        raise RuntimeError(f"timing {variant} in {tree} failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def compare(against: str, variants: list[str], threads: list[int], repeats: int, warmup: int,
            steps: int) -> dict:
    """Best sequences/s of this tree and of commit `against`, timed alternately, and their ratio.

    Args:
        against: the commit to compare with, checked out in a temporary `git worktree`.
        threads: the torch thread counts to time each variant at.
        repeats: measurements per tree, variant and thread count; the best is reported.
        warmup: untimed optimiser steps per measurement.
        steps: timed optimiser steps per measurement; a measurement is its fastest step.

    Returns:
        `against`, this tree's commit, the machine, `repeats`, `steps_timed` and one row per
        variant and thread count.

    Raises:
        RuntimeError: a measurement failed (its stderr is in the message).
        subprocess.CalledProcessError: `git worktree add` failed (e.g. an unknown commit).
    """
    from benchmarks.perf.simulator import machine

    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old), against],
                       check=True, capture_output=True)
        try:
            rows = []
            for variant in variants:
                for n in threads:
                    runs = {"this": [], "old": []}
                    for _ in range(repeats):
                        for name, tree in (("this", ROOT), ("old", old)):
                            runs[name].append(_measure(tree, variant, n, warmup, steps, {})["sequences_per_second"])
                            print(f"{variant} threads={n} {name}: {runs[name][-1]:.1f} seq/s", file=sys.stderr)
                    this, before = max(runs["this"]), max(runs["old"])
                    rows.append({"variant": variant, "threads": n, "sequences_per_second": round(this, 1),
                                 "before_sequences_per_second": round(before, 1), "ratio": round(this / before, 2),
                                 "runs": runs})
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], capture_output=True)
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return {"against": against, "this": head.stdout.strip(), "machine": machine(), "repeats": repeats,
            "steps_timed": steps, "rows": rows}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--variant", default="proposed")
    p.add_argument("--set", default="{}", help=argparse.SUPPRESS)
    p.add_argument("--against", default="964444c", help="the commit to compare with")
    p.add_argument("--variants", nargs="+", default=["proposed", "act"])
    p.add_argument("--threads", type=int, nargs="+", default=[2])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("--steps", type=int, default=8)
    p.add_argument("--out", type=Path, default=Path("results/speed/train_speed.json"))
    args = p.parse_args(argv)
    if args.worker:
        print(json.dumps(timed_steps(args.variant, args.threads[0], args.warmup, args.steps, json.loads(args.set))))
        return 0
    result = compare(args.against, args.variants, args.threads, args.repeats, args.warmup, args.steps)
    result["command"] = "python -m research.train_speed " + " ".join(argv if argv is not None else sys.argv[1:])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    for r in result["rows"]:
        print(f"{r['variant']:>9} {r['threads']} thread(s): {r['before_sequences_per_second']:6.1f} -> "
              f"{r['sequences_per_second']:6.1f} seq/s  ({r['ratio']:.2f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
