"""Render the README's pictures: the three camera views and a larger overview of the scene.

    python -m benchmarks.figures.pictures --out docs/img
"""

from __future__ import annotations

import argparse
from pathlib import Path

from kitchen_sim import render  # chooses MUJOCO_GL first

# isort: split

import imageio.v2 as imageio
import numpy as np

from kitchen_sim import constants as C
from kitchen_sim.env import KitchenEnv


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("docs/img"))
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    env = KitchenEnv("lid_opening")
    obs, _ = env.reset(seed=args.seed)
    scale = 4
    tiles = []
    for cam in C.CAMERAS:
        img = np.kron(obs["pixels"][cam], np.ones((scale, scale, 1), np.uint8))
        tiles.append(np.pad(img, ((0, 0), (0, 6), (0, 0)), constant_values=255))
    imageio.imwrite(args.out / "camera_views.png", np.concatenate(tiles, axis=1))
    big = render.CameraRenderer(env.physics.model, supersample=2)
    imageio.imwrite(args.out / "overview.png", big.render(env.physics.data, "overview", 240, 320))
    print(f"wrote {args.out / 'camera_views.png'} and {args.out / 'overview.png'}")


if __name__ == "__main__":
    main()
