"""Time one randomised copy of a dataset (`mgu rerender`, every factor on), written with the machine.

    python -m research.rerender_speed --data DATA [--workers 2] [--out results/speed/rerender_speed.json]

The copy goes to a temporary folder; the machine's load average before and after is recorded,
since other work on the machine slows the figure down (`--note` says what that work was).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

TIMED = {"camera_deg": 3.0, "camera_cm": 1.0, "light": 0.3, "colours": 0.1, "distractors": 3}


def time_rerender(data: Path, workers: int) -> dict:
    """Seconds to write one randomised copy of every episode of `data` with `workers` processes."""
    from kitchen_sim.rerender import rerender
    from kitchen_sim.visual import VisualRanges

    with tempfile.TemporaryDirectory() as tmp:
        load = os.getloadavg()
        t = time.perf_counter()
        summary = rerender(data, Path(tmp) / "copy", VisualRanges(**TIMED), copies=1, workers=workers,
                           progress=False)
        seconds = time.perf_counter() - t
    return {"episodes": summary["rendered"], "workers": workers, "factors": TIMED, "seconds": round(seconds, 1),
            "episodes_per_second": round(summary["rendered"] / seconds, 2),
            "load_average_before": [round(v, 2) for v in load],
            "load_average_after": [round(v, 2) for v in os.getloadavg()]}


def main(argv: list[str] | None = None) -> int:
    from benchmarks.perf.simulator import machine

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, required=True, help="the dataset to copy (e.g. the 180 demonstrations)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--note", default="", help="what else ran on the machine meanwhile")
    p.add_argument("--out", type=Path, default=Path("results/speed/rerender_speed.json"))
    args = p.parse_args(argv)
    result = {"command": "python -m research.rerender_speed --data DATA --workers " + str(args.workers),
              "time": time.strftime("%Y-%m-%dT%H:%M:%S"), "machine": machine(), "note": args.note,
              "rerender": time_rerender(args.data, args.workers)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
