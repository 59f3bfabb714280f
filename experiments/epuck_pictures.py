#!/usr/bin/env python
"""The pictures of docs/epuck.md: an overhead view and the robot camera at a few poses.

With ``--variations``, also ``variations.jpg`` (docs/variations.md; a JPEG, as its rows are
photographs): a row per room, the training room first and then every named variation
(sim/registration.py ``VARIATIONS``), each its overhead view and the camera at three poses: the room's home pose, facing the
west wall and facing the north wall, past the obstacle.

    python scripts/epuck_pictures.py --out docs/img
    python scripts/epuck_pictures.py --variations --out docs/img   # and the changed rooms
    python scripts/epuck_pictures.py --walls mosaic --out /tmp/mosaic   # the mosaic walls
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import cv2
import numpy as np

from sim.arena import HOME_POSE, WALL_STYLES, ArenaVariation
from sim.epuck import EpuckServoEnv
from sim.registration import VARIATIONS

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


#: The camera poses of a variation's row beside the room's home pose: facing the west wall
#: (the distractor's) from the east and the north wall (the goal's corners) from the south, past the obstacle.
VARIATION_POSES = ((0.28, -0.12, math.pi), (0.15, -0.25, math.pi / 2))
ROW_HEIGHT = 150
"""Pixels of a row of variations.jpg (the views are 240 high; scaled down to keep it small)."""


def room_row(name: str, options: dict, walls: str) -> np.ndarray:
    """One room: its overhead view and three camera views, scaled to :data:`ROW_HEIGHT`, named."""
    env = EpuckServoEnv(render_mode="rgb_array", walls=walls, **options)
    home = ArenaVariation(**options).home_pose
    env.reset(seed=0, options={"pose": home})
    views = [env.render()]
    for pose in (home, *VARIATION_POSES):
        observation, _ = env.reset(seed=0, options={"pose": pose})
        views.append(observation["image"])
    env.close()
    scaled = [cv2.resize(view, (round(view.shape[1] * ROW_HEIGHT / view.shape[0]), ROW_HEIGHT),
                         interpolation=cv2.INTER_AREA) for view in views]
    row = cv2.cvtColor(np.hstack(scaled), cv2.COLOR_RGB2BGR)
    cv2.putText(row, name, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 3)
    cv2.putText(row, name, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1)
    return row


def variations_sheet(path: Path, walls: str = "photos") -> Path:
    """``path``: the training room's row, then one per named variation."""
    rows = [room_row("training room", {}, walls)]
    rows += [room_row(f"{row.name} ({row.group})", dict(row.options), walls) for row in VARIATIONS]
    cv2.imwrite(str(path), np.vstack(rows), [cv2.IMWRITE_JPEG_QUALITY, 85])
    return path


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("docs/img"), help="folder for the PNGs (default: docs/img)")
    parser.add_argument(
        "--walls",
        choices=WALL_STYLES,
        default="photos",
        help="what the walls show (default: photos)",
    )
    parser.add_argument("--variations", action="store_true",
                        help="also variations.jpg: every named variation's room (docs/variations.md)")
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
    if args.variations:
        print(f"wrote {variations_sheet(args.out / 'variations.jpg', args.walls)}")


if __name__ == "__main__":
    main()
