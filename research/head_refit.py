"""Refit a trained run's current-step head by ridge regression into a new run folder (issue #34).

    python -m research.head_refit RUN --data DATA --out NEW_RUN

Reads ``RUN/best``, refits the last layer of its current-step head on DATA's training episodes
(the ridge strength chosen on its validation episodes, :mod:`mgu_policy.training.head_refit`) and writes
``NEW_RUN/best`` and ``NEW_RUN/last`` (the refitted policy), ``NEW_RUN/refit.json`` and copies of
the run's summary, config, metrics and command, so that ``mgu eval --run NEW_RUN`` scores it.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m research.head_refit", description=__doc__.split("\n")[0])
    parser.add_argument("run", type=Path, help="a trained MGU-family run folder (holding best/)")
    parser.add_argument("--data", type=Path, required=True, help="the dataset it was trained on")
    parser.add_argument("--out", type=Path, required=True, help="the new run folder (must not exist)")
    args = parser.parse_args(argv)
    if args.out.exists():
        parser.error(f"{args.out} exists; give a new folder (nothing is overwritten)")
    from benchmarks.protocol.agents import mgu_run_policy
    from mgu_policy import checkpoint
    from mgu_policy.training.data import check_compatible, load_split, read_meta
    from mgu_policy.training.head_refit import refit_head

    policy = mgu_run_policy(parser, args.run)
    try:
        check_compatible(read_meta(args.data), policy.config)
        train = load_split(args.data, "train")
        val = load_split(args.data, "val")
    except (OSError, ValueError) as err:
        parser.error(f"{args.data}: {err}")
    mean, std = policy.action_mean.cpu(), policy.action_std.cpu()
    start = time.perf_counter()
    report = refit_head(policy, train.normalised(mean, std), val.normalised(mean, std))
    report |= {"source": str(args.run), "data": str(args.data),
               "seconds": round(time.perf_counter() - start, 1),
               "command": "python -m research.head_refit " + " ".join(sys.argv[1:] if argv is None else argv)}
    tmp = args.out.with_name(args.out.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    for name in ("best", "last"):
        checkpoint.save(policy, tmp / name)
    for name in ("summary.json", "config.json", "metrics.jsonl", "train_command.json"):
        if (args.run / name).is_file():
            shutil.copy2(args.run / name, tmp / name)
    (tmp / "refit.json").write_text(json.dumps(report, indent=1) + "\n")
    tmp.rename(args.out)
    print(f"refit: chose {report['chosen']} (val MSE {report['val_mse'][report['chosen']]:.4f}, "
          f"trained {report['val_mse']['trained']:.4f}) in {report['seconds']} s; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
