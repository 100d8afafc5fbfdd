"""The `mgu rerender` subcommand: randomised copies of a dataset, rendered again from its stored states."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

from benchmarks.cli.args import MAX_WORKERS, float_in, folder_arg, int_in, positive_int, seed_int, workers_int
from benchmarks.cli.vocabulary import add_old_option, add_old_positional
from kitchen_sim.visual.ranges import LIGHT_TILT_DEG, LIGHT_TINT, LIMITS


def factor(name: str, unit: str) -> Callable[[str], float]:
    """An argparse ``type=``: the size of randomisation factor `name`, from 0 to its limit."""
    return float_in(0.0, LIMITS[name], unit)


def add_rerender(sub: argparse._SubParsersAction) -> None:
    """Register `mgu rerender DATA --out DATA2 ...` on the `mgu` parser's subcommands."""
    s = sub.add_parser(
        "rerender", help="randomised copies of a dataset: same actions, images rendered again (camera, light, colours, props)",
        description="Render every episode of DATA again from its stored simulator states under randomised visual "
                    "conditions, K copies each (same actions and labels, new images), into a new dataset OUT that "
                    "`mgu validate` and `mgu train` read. Every factor is off by default; with all off the copies "
                    "reproduce the stored images. Copy k of an episode is a pure function of --seed, the episode and "
                    "k. OUT appears only when complete; the same command again resumes an interrupted run.")
    s.add_argument("--data", type=Path, help="dataset folder written by `mgu demos` (required)")
    add_old_positional(s, "DATA", "--data", "data", required=True, type=Path)
    s.add_argument("--out", type=folder_arg, required=True, help="new (or empty) folder for the copies")
    s.add_argument("--copies", type=positive_int, default=1, metavar="K", help="copies of every episode (default 1)")
    s.add_argument("--camera-deg", type=factor("camera_deg", " degrees"), default=0.0, metavar="D",
                   help=f"turn each camera about a random axis by up to D degrees, per episode (0 to "
                        f"{LIMITS['camera_deg']:g}; default 0)")
    s.add_argument("--camera-cm", type=factor("camera_cm", " cm"), default=0.0, metavar="C",
                   help=f"move each camera in a random direction by up to C cm, per episode (0 to "
                        f"{LIMITS['camera_cm']:g}; default 0)")
    s.add_argument("--light", type=factor("light", ""), default=0.0, metavar="L",
                   help=f"scale every light by a factor in [1-L, 1+L], tint its colour by up to L x {LIGHT_TINT:g} "
                        f"per channel and turn the ceiling light by up to L x {LIGHT_TILT_DEG:g} degrees (0 to "
                        f"{LIMITS['light']:g}; default 0)")
    s.add_argument("--colours", type=factor("colours", ""), default=0.0, metavar="S",
                   help="shift the colour of the counter, the sink and each prop by up to S per RGB channel "
                        f"(colours in [0, 1]; S from 0 to {LIMITS['colours']:g}; default 0)")
    s.add_argument("--distractors", type=int_in(0, LIMITS["distractors"]), default=0, metavar="N",
                   help=f"stand N visual-only objects on the counter (0 to {LIMITS['distractors']}; default 0)")
    s.add_argument("--props-cm", type=factor("props_cm", " cm"), default=0.0, metavar="P",
                   help="draw the props the episode's task never touches nor aims at moved by up to P cm per "
                        f"coordinate, per episode (visual only; 0 to {LIMITS['props_cm']:g}; default 0): their "
                        "places stop telling the training episodes apart")
    s.add_argument("--copy-seed", type=seed_int, default=0,
                   help="seed of the copies' draws (default 0): the same seed, the same copies")
    add_old_option(s, "--seed", "--copy-seed", "copy_seed", type=seed_int)
    s.add_argument("--keep-source", action="store_true",
                   help="also put the source episodes, unchanged, in OUT (copy 0 of each)")
    s.add_argument("--workers", type=workers_int, default=2, help=f"processes, 1 to {MAX_WORKERS} (default 2)")
    s.set_defaults(func=cmd_rerender)


def cmd_rerender(args: argparse.Namespace) -> int:
    from benchmarks.cli.common import write_config
    from kitchen_sim.rerender import rerender
    from kitchen_sim.visual import VisualRanges

    ranges = VisualRanges(camera_deg=args.camera_deg, camera_cm=args.camera_cm, light=args.light,
                          colours=args.colours, distractors=args.distractors, props_cm=args.props_cm)
    summary = rerender(args.data, args.out, ranges, copies=args.copies, seed=args.copy_seed,
                       keep_source=args.keep_source, workers=args.workers)
    write_config(Path(args.out) / "rerender_config.json", args)
    print(json.dumps(summary))
    return 0
