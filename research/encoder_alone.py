"""The encoder-alone localisation reference: how well a view encoder, trained on nothing but the layout, reads it.

    python -m research.encoder_alone --encoder paper --train 160 2000 --out results/encoders/reference/encoder_alone_paper

Fresh view encoders of the chosen ``--encoder`` (the MGU rows' sizes) are trained alone by
`mgu_policy.training.pretrain.pretrain_encoders` (linear heads on the first FC layer's image part, the
recipe's crop and brightness) to regress the 14-number layout from one frame of each of
``--train`` rendered layouts (`kitchen_sim.layout_frames`, arm at home), and scored on 300
held-out layouts: the RMSE per object position in cm, per view. It is what the aiming study
(results/encoders.md) compares a policy's own read-outs (`research.perception`) with: the
layout an encoder *can* carry at this image size.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from kitchen_sim.layout_frames import render_layouts
from kitchen_sim.layout_targets import LAYOUT_NAMES, OBJECTS

HELD_OUT = 300


def object_cm(rmse: np.ndarray) -> dict[str, float]:
    """Per object, the RMSE over its x and y, in cm, from a ``(14,)`` RMSE in metres."""
    return {o: round(float(np.sqrt((rmse[2 * i] ** 2 + rmse[2 * i + 1] ** 2) / 2)) * 100, 3)
            for i, o in enumerate(OBJECTS)}


def run_one(encoder: str, train_layouts: int, steps: int, held_out: tuple, seed: int) -> dict:
    import torch

    from mgu_policy.training.augment import AugmentParams
    from mgu_policy.training.pretrain import localisation_rmse, pretrain_encoders
    from mgu_policy.variants import build_policy, make_config

    config = make_config("proposed", encoder=encoder)
    torch.manual_seed(seed)
    encoders = build_policy(config).encoders
    images, targets = render_layouts(train_layouts, skip=HELD_OUT)
    started = time.perf_counter()
    fit = pretrain_encoders(encoders, images, targets, steps=steps, seed=seed, augment=AugmentParams.from_config(config))
    seconds = time.perf_counter() - started
    rmse = localisation_rmse(encoders, fit, *held_out)
    per_view = {cam: object_cm(r) for cam, r in rmse.items()}
    return {"encoder": encoder, "train_layouts": train_layouts, "steps": steps, "seconds": round(seconds, 1),
            **fit.metrics, "held_out_cm": per_view,
            "median_cm": {cam: statistics.median(v.values()) for cam, v in per_view.items()}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--encoder", default="paper", choices=("paper", "coords", "keypoints"))
    p.add_argument("--train", type=int, nargs="+", default=[160, 2000], help="training layouts, one run each")
    p.add_argument("--steps", type=int, default=1500, help="AdamW steps of 64 frames (default 1500)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True, help="output prefix: writes .json and .md")
    args = p.parse_args(argv)
    if min(args.train) < 2 or args.steps < 1:
        p.error("--train needs at least 2 layouts and --steps at least 1")
    held_out = render_layouts(HELD_OUT)
    runs = [run_one(args.encoder, n, args.steps, held_out, args.seed) for n in args.train]
    command = " ".join(["python -m research.encoder_alone", *(sys.argv[1:] if argv is None else argv)])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    Path(f"{args.out}.json").write_text(json.dumps({"command": command, "held_out": HELD_OUT,
                                                    "targets": LAYOUT_NAMES, "runs": runs}, indent=1) + "\n")
    lines = [f"Encoder `{args.encoder}` trained alone on the layout, scored on {HELD_OUT} held-out layouts "
             f"(RMSE per object, cm). `{command}`", "", "| layouts | view | " + " | ".join(OBJECTS) + " | seconds |",
             "|---|---|" + "---|" * (len(OBJECTS) + 1)]
    for r in runs:
        for cam, cm in r["held_out_cm"].items():
            lines.append(f"| {r['train_layouts']} | {cam} | " + " | ".join(f"{cm[o]:.2f}" for o in OBJECTS)
                         + f" | {r['seconds']} |")
    Path(f"{args.out}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
