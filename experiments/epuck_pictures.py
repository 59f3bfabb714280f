#!/usr/bin/env python
"""The pictures of docs/epuck.md: an overhead view and the robot camera at a few poses.

    python scripts/epuck_pictures.py --out docs/img
    python scripts/epuck_pictures.py --walls mosaic --out /tmp/mosaic   # the mosaic walls
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import cv2
import numpy as np

from sim.arena import HOME_POSE, WALL_STYLES
from sim.epuck import EpuckServoEnv

#: (x, y, yaw) of the camera views: home, facing the obstacle, facing the goal corner from afar,
#: close to the goal, along a wall.
CAMERA_POSES = (
    HOME_POSE,
    (-0.25, 0.0, 0.0),
    (-0.25, -0.25, math.pi / 4),
    (0.1, 0.0, math.pi / 2),
    (0.0, -0.28, math.pi),
    (0.28, -0.2, math.pi / 2),
)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("docs/img"), help="folder for the PNGs (default: docs/img)")
    parser.add_argument(
        "--walls",
        choices=WALL_STYLES,
        default="photos",
        help="what the walls show (default: photos)",
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    env = EpuckServoEnv(render_mode="rgb_array", walls=args.walls)
    env.reset(seed=0, options={"pose": HOME_POSE})
    cv2.imwrite(str(args.out / "epuck_overhead.png"), cv2.cvtColor(env.render(), cv2.COLOR_RGB2BGR))
    views = []
    for pose in CAMERA_POSES:
        observation, _ = env.reset(seed=0, options={"pose": pose})
        views.append(cv2.cvtColor(observation["image"], cv2.COLOR_RGB2BGR))
    sheet = np.vstack([np.hstack(views[:3]), np.hstack(views[3:])])
    cv2.imwrite(str(args.out / "epuck_camera_views.png"), sheet)
    env.close()
    print(f"wrote {args.out / 'epuck_overhead.png'} and {args.out / 'epuck_camera_views.png'}")


if __name__ == "__main__":
    main()
