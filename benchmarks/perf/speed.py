"""`mgu perf`: speed figures of the simulator and the policies, written to JSON with the machine."""

from __future__ import annotations

import json
import time
from pathlib import Path


def policy_figures() -> dict:
    """Training throughput (sequences/s, all threads) and act() latency (1 thread) per model.

    For `proposed` and `act` at their default configs, on a synthetic batch of 20 sequences x 60
    steps: optimiser steps for 10 s, then the median of 60 `act()` calls.
    """
    import torch

    from mgu_policy.variants import build_policy, make_config

    out = {}
    for variant in ("proposed", "act"):
        config = make_config(variant)
        policy = build_policy(config)
        params = sum(p.numel() for p in policy.parameters())
        batch = _synthetic_batch(config, batch=20, steps=60)
        optimizer = torch.optim.AdamW(policy.parameters(), lr=1e-3)
        policy.train()
        for _ in range(2):  # warm-up
            loss, _ = policy(batch)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        n, t = 0, time.perf_counter()
        while time.perf_counter() - t < 10:
            loss, _ = policy(batch)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            n += 1
        throughput = n * 20 / (time.perf_counter() - t)
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        policy.eval()
        policy.reset()
        import numpy as np

        images = {c: np.zeros((*config.image_shapes[c], 3), np.uint8) for c in config.camera_names}
        for _ in range(5):
            policy.act(images, 0)
        lat = []
        for _ in range(60):
            s = time.perf_counter()
            policy.act(images, 0)
            lat.append((time.perf_counter() - s) * 1e3)
        torch.set_num_threads(threads)
        out[variant] = {"parameters": params, "train_sequences_per_s": round(throughput, 1),
                        "train_threads": threads, "act_ms_median_1_thread": round(float(np.median(lat)), 3)}
    return out


def runtime_figures(export_dirs: list[Path]) -> dict:
    """Per-step latency of the torch-free runtime (one onnxruntime thread) for each export."""
    import numpy as np

    from mgu_policy.robot.runtime import PolicyRuntime

    out = {}
    for export_dir in export_dirs:
        runtime = PolicyRuntime(export_dir, threads=1)
        deploy = runtime.deploy
        images = {c["name"]: np.zeros((c["height"], c["width"], 3), np.uint8) for c in deploy["cameras"]}
        task = deploy["tasks"][0]
        runtime.reset()
        for _ in range(5):
            runtime.step(images, task)
        lat = []
        for _ in range(200):
            if len(lat) % 60 == 0:
                runtime.reset()
            t = time.perf_counter()
            runtime.step(images, task)
            lat.append((time.perf_counter() - t) * 1e3)
        out[Path(export_dir).name] = {"step_ms_median_1_thread": round(float(np.median(lat)), 3),
                                      "step_ms_p95": round(float(np.percentile(lat, 95)), 3)}
    return out


def demo_figures(per_task: int = 36, workers: int = 2) -> dict:
    """Wall-clock time to generate the demonstration set from scratch, in a temporary folder."""
    import tempfile

    from kitchen_sim.generate import generate

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        summary = generate(Path(tmp) / "data", per_task=per_task, workers=workers, progress=False)
        seconds = time.perf_counter() - t
    return {"episodes": summary["episodes"], "workers": workers, "seconds": round(seconds, 1),
            "expert_failures_skipped": summary["failures"]}


def _synthetic_batch(config, batch: int, steps: int) -> dict:
    import torch

    g = torch.Generator().manual_seed(0)
    images = {c: torch.randint(0, 256, (batch, steps, *config.image_shapes[c], 3), generator=g, dtype=torch.uint8)
              for c in config.camera_names}
    return {"images": images, "task": torch.randint(0, config.num_tasks, (batch,), generator=g),
            "action": torch.randn(batch, steps, config.action_dim, generator=g),
            "mask": torch.ones(batch, steps, dtype=torch.bool)}


def run_perf(args) -> int:
    """Measure what `args.what` (and `args.exported`) asks for, merge it into `args.out`, print it.

    Figures already in `args.out` from other `--what` runs are kept unless measured again;
    `commands` records, per section, the command that measured it (`command`: the latest).
    Returns the exit code, 0.
    """
    from benchmarks.perf.simulator import machine, measure_env

    command = f"mgu perf --what {' '.join(args.what)}" + (f" --exported {' '.join(map(str, args.exported))}"
                                                        if args.exported else "") + f" --out {args.out}"
    result = {"machine": machine(), "time": time.strftime("%Y-%m-%dT%H:%M:%S"), "command": command}
    if "env" in args.what:
        result["env"] = measure_env()
    if "demos" in args.what:
        result["demos"] = demo_figures()
    if "policy" in args.what:
        result["policy"] = policy_figures()
    if args.exported:
        result["runtime"] = runtime_figures(args.exported)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists():  # keep figures measured by other `--what` runs
        previous = json.loads(out.read_text())
        previous.update(result)
        result = previous
    measured = [*args.what, *(["runtime"] if args.exported else [])]  # the sections this run wrote
    result["commands"] = {**result.get("commands", {}), **dict.fromkeys(measured, command)}
    out.write_text(json.dumps(result, indent=1))
    print(json.dumps(result, indent=1))
    return 0
