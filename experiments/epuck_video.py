#!/usr/bin/env python
"""Animated GIF of a trained e-puck model driving from held-out start poses (README, docs).

    python scripts/epuck_video.py --model runs/epuck/model.json --out docs/img/epuck_run.gif
    python scripts/epuck_video.py --model RUN/model.json --out x.gif --starts 1 --no-first-successes

Each frame shows the overhead view, zoomed to the arena, with the robot's trail (left)
and the robot camera (right) with the decision's scanpath: the FOA circles (radius
``agent.config.radius``, the first one bold) in the order visited, a line through them
and the word read at each. The caption gives the start seed, step, action and, at the
end, "goal", "collision" or "time limit"; an episode's last frame is held about 1 s.

With --first-successes (the default) the GIF shows the first --starts held-out seeds
(--seed, --seed+1, ..., at most 20 tried) on which the greedy rollout reaches the goal,
topped up with the first seeds that do not if too few do (with a warning). Rollouts use
the task the model was trained on (eval_epuck.training_task). ``info["pose"]`` only
draws the trail; the agent decides from the camera image alone. --width scales the
frames (default 640: two 320x240 panels side by side); the GIF is narrowed, down to
320 pixels at the least, until it fits --max-mb (default 3 MB).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from experiments.epuck import training_task
from experiments.runkit import refuse
from learner import SaccadeTreeAgent

MAX_SEEDS = 20  # seeds tried with --first-successes
PANEL_W, PANEL_H, CAPTION_H = 320, 240, 22  # each panel as rendered; caption strip height
ZOOM = 1.4  # the overhead view is cropped to its centre this much: the arena fills it
FONT = cv2.FONT_HERSHEY_SIMPLEX




def overhead_pixel(env, x: float, y: float, z: float = 0.02) -> tuple[float, float]:
    """Where the world point (x, y, z) shows in the 240x320 overhead view (pinhole camera)."""
    sim = env.unwrapped
    camera = sim.model.camera("overhead")
    position, axes = sim.data.cam_xpos[camera.id], sim.data.cam_xmat[camera.id].reshape(3, 3)
    local = axes.T @ (np.array([x, y, z]) - position)  # camera frame: looks along -z
    focal = (PANEL_H / 2) / np.tan(np.radians(sim.model.cam_fovy[camera.id]) / 2)
    u, v = focal * local[0] / -local[2], -focal * local[1] / -local[2]
    return PANEL_W / 2 + ZOOM * u, PANEL_H / 2 + ZOOM * v  # in the zoomed view


def shot(env, observation, trail, traversal, caption) -> dict:
    """What one frame shows, unscaled: the zoomed overhead view, the camera, trail and scanpath."""
    w, h = round(PANEL_W / ZOOM / 2), round(PANEL_H / ZOOM / 2)
    crop = env.render()[PANEL_H // 2 - h : PANEL_H // 2 + h, PANEL_W // 2 - w : PANEL_W // 2 + w]
    return {
        "overhead": cv2.resize(crop, (PANEL_W, PANEL_H), interpolation=cv2.INTER_AREA),
        "camera": observation["image"],
        "trail": [overhead_pixel(env, x, y) for x, y, _ in trail],
        "scanpath": traversal.scanpath if traversal else (),
        "words": traversal.words if traversal else (),
        "caption": caption,
    }


def compose(view: dict, radius: int, scale: float) -> np.ndarray:
    """One RGB frame: overhead with trail | camera with scanpath, caption strip below."""
    size = (round(PANEL_W * scale), round(PANEL_H * scale))
    top = cv2.resize(view["overhead"], size, interpolation=cv2.INTER_AREA)
    points = (np.array(view["trail"]) * scale).astype(np.int32)
    cv2.polylines(top, [points], False, (255, 60, 60), 2, cv2.LINE_AA)
    cv2.circle(top, tuple(int(c) for c in points[0]), 3, (255, 255, 255), -1)  # the start
    camera = cv2.resize(view["camera"], size, interpolation=cv2.INTER_AREA)
    foas = (np.array(view["scanpath"], float).reshape(-1, 2) * scale).astype(np.int32)
    cv2.polylines(camera, [foas], False, (255, 160, 0), 1, cv2.LINE_AA)
    r = max(2, round(radius * scale))
    for i, ((x, y), word) in enumerate(zip(foas.tolist(), view["words"], strict=False)):
        cv2.circle(camera, (x, y), r, (255, 255, 0), 2 if i == 0 else 1, cv2.LINE_AA)
        cv2.putText(camera, str(word), (x + r, y - r), FONT, 0.35, (255, 255, 0), 1, cv2.LINE_AA)
    strip = np.full((CAPTION_H, 2 * size[0], 3), 24, np.uint8)
    cv2.putText(strip, view["caption"], (6, 15), FONT, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return np.vstack([np.hstack([top, camera]), strip])


def episode(agent, env, seed: int, max_steps: int | None, record: bool = True):
    """Greedy rollout from ``env.reset(seed=seed)``: (shots, outcome); no shots unless record."""
    observation, info = env.reset(seed=seed)
    agent.begin_episode()
    trail, shots, step, outcome = [info["pose"]], [], 0, "time limit"
    while max_steps is None or step < max_steps:
        traversal, action = agent.decide(observation)
        caption = f"start seed {seed}   step {step}   {agent.action_names_[action]}"
        if record:
            shots.append(shot(env, observation, trail, traversal, caption))
        observation, reward, terminated, truncated, info = env.step(action)
        trail.append(info["pose"])
        step += 1
        if terminated or truncated:
            outcome = "time limit" if truncated else "goal" if reward > 0 else "collision"
            break
    if record:
        shots.append(
            shot(env, observation, trail, None, f"start seed {seed}   step {step}   {outcome}")
        )
    return shots, outcome


def write_gif(path: Path, frames, durations) -> int:
    """A looping GIF on one 256-colour palette (unchanged pixels then cost nothing); its bytes."""
    path.parent.mkdir(parents=True, exist_ok=True)
    sample = np.vstack(frames[:: max(1, len(frames) // 8)])  # about 8 frames pick the palette
    palette = Image.fromarray(sample).quantize(256, dither=Image.Dither.NONE)
    pictures = [
        Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames
    ]
    milliseconds = [round(d) for d in durations]
    options = {"save_all": True, "duration": milliseconds, "loop": 0, "optimize": True}
    pictures[0].save(path, append_images=pictures[1:], **options)
    return path.stat().st_size


def write_mp4(path: Path, frames, durations, fps: float) -> None:
    """The same frames as an MP4 (mp4v, even size), each repeated for its duration."""
    path.parent.mkdir(parents=True, exist_ok=True)
    height, width = (n // 2 * 2 for n in frames[0].shape[:2])
    video = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height))
    for image, duration in zip(frames, durations, strict=True):
        for _ in range(max(1, round(duration * fps / 1000))):
            video.write(cv2.cvtColor(image[:height, :width], cv2.COLOR_RGB2BGR))
    video.release()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--model", type=Path, required=True, help="model.json of train_epuck.py")
    parser.add_argument("--out", type=Path, required=True, help="the GIF to write")
    for flag, kind, default, text in (
        ("--starts", int, 3, "episodes shown (default: 3)"),
        ("--seed", int, 1000, "seed of the first held-out start (default: 1000)"),
        ("--fps", float, 4.0, "frames per second (default: 4)"),
        ("--max-steps", int, None, "decisions per episode at most (default: the task's limit)"),
        ("--width", int, 640, "GIF width, both panels (default: 640, full size; see --max-mb)"),
        ("--max-mb", float, 3.0, "narrow the GIF until it fits this size (default: 3 MB)"),
        ("--mp4", Path, None, "also write the frames as an MP4 (mp4v) here"),
    ):
        parser.add_argument(flag, type=kind, default=default, help=text)
    parser.add_argument(
        "--first-successes",
        action=argparse.BooleanOptionalAction,
        default=True,
        help=f"show the first --starts seeds that reach the goal (of {MAX_SEEDS} tried)",
    )
    return parser


def main(argv=None) -> dict:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.model.is_file():
        refuse(f"model file {args.model} does not exist")
    if args.starts < 1 or args.fps <= 0 or args.width < 64 or (args.max_steps or 1) < 1:
        refuse("--starts and --max-steps must be >= 1, --fps > 0 and --width >= 64")
    try:
        agent = SaccadeTreeAgent.load(args.model)
    except (ValueError, KeyError) as error:
        refuse(f"cannot load {args.model}: {error}")
    env = training_task(args.model).make_env()
    env.unwrapped.render_mode = "rgb_array"  # render() only checks this; the rest is the same env
    hold = max(1, round(args.fps))  # frames: the end of an episode shows about 1 s
    seeds = list(range(args.seed, args.seed + args.starts))
    if args.first_successes:  # a first pass without pictures picks the seeds to show
        goals, misses = [], []
        for seed in range(args.seed, args.seed + MAX_SEEDS):
            if len(goals) == args.starts:
                break
            reached = episode(agent, env, seed, args.max_steps, record=False)[1] == "goal"
            (goals if reached else misses).append(seed)
        seeds = sorted(goals + misses[: args.starts - len(goals)])
        last = args.seed + len(goals) + len(misses) - 1
        print(f"seeds reaching the goal (of {args.seed}..{last} tried): {goals}")
        if len(goals) < args.starts:
            print(f"warning: fewer than {args.starts} reach the goal; showing seeds {seeds}")
    shots, outcomes, durations = [], [], []
    for seed in seeds:
        recorded, outcome = episode(agent, env, seed, args.max_steps)
        print(f"seed {seed}: {outcome} after {len(recorded) - 1} steps")
        shots += recorded
        outcomes.append(outcome)
        durations += [1000 / args.fps] * (len(recorded) - 1) + [1000 / args.fps * hold]
    env.close()
    width = args.width
    while True:  # narrower until the GIF fits --max-mb (320 pixels at the least)
        frames = [compose(view, agent.config.radius, width / (2 * PANEL_W)) for view in shots]
        size = write_gif(args.out, frames, durations)
        print(f"{width} pixels wide: {size / 1e6:.2f} MB")
        if size <= args.max_mb * 1e6 or width <= 320:
            break
        width = max(320, int(width * min(0.9, (args.max_mb * 1e6 / size) ** 0.5)) // 2 * 2)
    print(
        f"wrote {args.out}: {len(frames)} frames, {frames[0].shape[1]}x{frames[0].shape[0]}, "
        f"{size / 1e6:.2f} MB; seeds {seeds}: {outcomes}"
    )
    if args.mp4:
        write_mp4(args.mp4, frames, durations, args.fps)
        print(f"wrote {args.mp4}")
    result = {"seeds": seeds, "outcomes": outcomes, "frames": len(frames), "bytes": size}
    return {**result, "width": width}


if __name__ == "__main__":
    main()
