"""The validation diagnostics of a trained checkpoint (loss terms, per-joint RMSE, KL and the
gap between view and fused latents), for runs whose metrics.jsonl predates a diagnostic."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def checkpoint_diagnostics(run: Path, data: Path, which: str = "best") -> dict[str, float]:
    """`mgu_policy.training.validation.validate` of ``run/which`` on the val split of ``data``.

    Raises:
        FileNotFoundError: no checkpoint ``run/which``.
        ValueError: ``data`` has no val episodes.
    """
    from mgu_policy import checkpoint
    from mgu_policy.training.data import load_split, read_meta
    from mgu_policy.training.validation import validate

    if not (Path(run) / which / "model.safetensors").is_file():
        raise FileNotFoundError(f"no checkpoint {Path(run) / which}; train one with `mgu train --out {run}`")
    policy = checkpoint.load(Path(run) / which)
    val = load_split(data, "val")
    if len(val) == 0:
        raise ValueError(f"{data} has no episodes with split 'val'")
    val = val.normalised(policy.action_mean, policy.action_std)
    return validate(policy, val, batch_size=20, device=policy.action_mean.device,
                    action_names=read_meta(data).action_names)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("run", type=Path, help="run folder written by `mgu train`")
    p.add_argument("--data", type=Path, required=True, help="the dataset it was trained on")
    p.add_argument("--which", default="best", choices=("best", "last"))
    p.add_argument("--out", type=Path, required=True, help="JSON file to write")
    args = p.parse_args(argv)
    values = {"run": str(args.run), "checkpoint": args.which, "data": str(args.data),
              **checkpoint_diagnostics(args.run, args.data, args.which)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(values, indent=1) + "\n")
    print(json.dumps(values, indent=1))


if __name__ == "__main__":
    main()
