"""Summarise a recorded run and render its decisions as a video.

Reads a run log written by :class:`recording.McapRecorder` (a killed run's
truncated file too) and prints the episodes, returns and the tree's growth per
phase (``/metrics/phase``). With ``--sizes`` it prints, per phase, the share of the
decisions recorded in full and each topic's bytes per such decision (before the chunks'
compression; docs/reliability.md, 'What the log's bytes per decision are made of'). With ``--video`` it draws each recorded image with
what ``/camera/foa`` holds (the FOA circles of radius ``r``, the scanpath, the
word read at each FOA) and the step's action and reward, as Foxglove's Image
panel shows them. With ``--map`` it draws, from the log alone, the arena as ``/arena``
holds it seen from above and the robot's path (``/tf``) in every episode recorded in full,
the first phase's beside the last's: a room changed for relearning (``train_epuck.py
--from ... --variant ...``) shows there as Foxglove's 3D panel shows it.

Examples
--------
    python scripts/replay.py runs/gridworld/run.mcap
    python scripts/replay.py runs/gridworld/run.mcap --video replay.mp4 --fps 4
    python scripts/replay.py runs/epuck/log.mcap --sizes
    python scripts/replay.py runs/epuck_nw/log.mcap --map paths.png
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

import cv2
import numpy as np

from experiments.runkit import refuse
from recording import RunLog, read_run
from recording.channels import (
    ARENA_TOPIC,
    EPISODE_TOPIC,
    FOA_TOPIC,
    IMAGE_TOPIC,
    PHASE_TOPIC,
    PIXEL_CENTRE_OFFSET,
    STEP_TOPIC,
    TF_TOPIC,
    WORLD_FRAME,
)


def summarize(run: RunLog, path: Path) -> str:
    """A text summary: file state, config, episodes and returns, then one line per phase."""
    lines = [
        f"{path}: "
        + ("complete" if run.complete else "truncated (no footer): every flushed episode was read")
    ]
    config = run.metadata.get("config", {})
    if config:
        lines.append("config: " + ", ".join(f"{key}={value}" for key, value in config.items()))
    episodes = run.messages(EPISODE_TOPIC)
    returns = [episode["return"] for episode in episodes]
    lines.append(
        f"episodes: {len(episodes)} (steps: {sum(e['steps'] for e in episodes)}, "
        f"decisions recorded with images: {len(run.get(IMAGE_TOPIC, []))})"
    )
    if returns:
        tenth = max(1, len(returns) // 10)
        lines.append(
            f"returns: mean {np.mean(returns):.3f}; "
            f"first {tenth} episodes {np.mean(returns[:tenth]):.3f}, "
            f"last {tenth} episodes {np.mean(returns[-tenth:]):.3f}; "
            f"successes {sum(e['success'] for e in episodes)}/{len(episodes)}"
        )
    phases = run.messages(PHASE_TOPIC)
    if phases:
        lines.append("phases (states over time):")
        lines.append(
            f"{'phase':>5}  {'kind':<11} {'states':>6} {'depth':>6} {'return':>8} "
            f"{'success':>7} {'aliased':>7} {'splits':>6}"
        )
        for phase in phases:
            lines.append(
                f"{phase['phase']:>5}  {phase['phase_kind']:<11} {phase['n_states']:>6} "
                f"{phase['avg_depth']:>6.2f} {_number(phase['mean_return']):>8} "
                f"{_number(phase['success_rate']):>7} {phase['n_aliased']:>7} "
                f"{phase['n_splits']:>6}"
            )
    return "\n".join(lines)


def sizes(run: RunLog) -> str:
    """Per phase: decisions, the share recorded in full (their ``/camera/image`` messages
    over the phase's decisions) and each topic's bytes per decision recorded in full, the
    messages counted up to the phase end's log time."""
    ends = run.get(PHASE_TOPIC, [])
    if not ends:
        return "sizes: the run has no phase ends"
    topics = sorted(topic for topic in run if topic != PHASE_TOPIC)
    short = [topic.rsplit("/", 1)[-1] for topic in topics]
    lines = [
        "bytes per decision recorded in full, by topic, per phase:",
        f"{'phase':>5} {'decisions':>9} {'share':>6} " + " ".join(f"{name:>8}" for name in short),
    ]
    cursor, start, decisions = {topic: 0 for topic in topics}, -1, 0
    for end in ends:
        totals = dict.fromkeys(topics, 0)
        for topic in topics:
            logged, size = run[topic], run.sizes[topic]
            while cursor[topic] < len(logged) and logged[cursor[topic]].log_time <= end.log_time:
                totals[topic] += size[cursor[topic]]
                cursor[topic] += 1
        recorded = cursor.get(IMAGE_TOPIC, 0) - max(start, 0)
        start = cursor.get(IMAGE_TOPIC, 0)
        phase_decisions, decisions = end.message["decisions"] - decisions, end.message["decisions"]
        per = [f"{totals[topic] / recorded:>8.0f}" if recorded else f"{'-':>8}" for topic in topics]
        share = recorded / phase_decisions if phase_decisions else 0.0
        lines.append(f"{end.message['phase']:>5} {phase_decisions:>9} {share:>6.3f} " + " ".join(per))
    return "\n".join(lines)


def _number(value) -> str:
    return "-" if value is None else f"{value:.3f}"


def _bgr(color) -> tuple[int, int, int]:
    return (round(255 * color.b), round(255 * color.g), round(255 * color.r))


def _pixel(point, scale: int) -> tuple[int, int]:
    # Annotation positions have their origin at the corner of pixel (0, 0);
    # cv2 draws at pixel indices.
    return (
        round((point.x - PIXEL_CENTRE_OFFSET) * scale),
        round((point.y - PIXEL_CENTRE_OFFSET) * scale),
    )


def draw_frame(image_bgr: np.ndarray, annotations, step: dict | None, scale: int) -> np.ndarray:
    """The image scaled by ``scale``, with the ``/camera/foa`` annotations and the step drawn."""
    frame = (
        cv2.resize(image_bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
        if scale != 1
        else image_bgr.copy()
    )
    if annotations is not None:
        for path in annotations.points:
            points = np.array([_pixel(p, scale) for p in path.points], np.int32)
            if len(points) > 1:
                cv2.polylines(frame, [points], False, _bgr(path.outline_color), 1, cv2.LINE_AA)
        for circle in annotations.circles:
            radius = round(circle.diameter / 2 * scale)
            cv2.circle(
                frame,
                _pixel(circle.position, scale),
                radius,
                _bgr(circle.outline_color),
                1,
                cv2.LINE_AA,
            )
        for text in annotations.texts:
            cv2.putText(
                frame,
                text.text,
                _pixel(text.position, scale),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.35 * scale,
                _bgr(text.text_color),
                1,
                cv2.LINE_AA,
            )
    if step is not None:
        caption = (
            f"ep {step['episode']} step {step['step']}  s={step['state']}  "
            f"{step['action_name']}  r={step['reward']:+.2f}"
        )
        height = frame.shape[0]
        cv2.rectangle(frame, (0, height - 16), (frame.shape[1], height), (0, 0, 0), -1)
        cv2.putText(
            frame,
            caption,
            (3, height - 4),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.38,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
    return frame


def _open_writer(path: Path, fps: float, size: tuple[int, int]) -> tuple[cv2.VideoWriter, Path]:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    if writer.isOpened():
        return writer, path
    fallback = path.with_suffix(".avi")
    print(
        f"this OpenCV build cannot write {path.suffix or 'mp4'} with the mp4v codec; "
        f"writing Motion-JPEG {fallback} instead",
        file=sys.stderr,
    )
    writer = cv2.VideoWriter(str(fallback), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    if not writer.isOpened():
        raise RuntimeError(
            f"OpenCV can write neither mp4v nor MJPG video to {path.parent}; "
            "check the folder is writable and opencv-python-headless is installed"
        )
    return writer, fallback


def render_video(run: RunLog, path: Path, fps: float, scale: int) -> tuple[Path, int]:
    """Write every recorded image with its scanpath; return the file written and frame count."""
    images = run.get(IMAGE_TOPIC, [])
    if not images:
        raise ValueError(
            "the run has no recorded images: it was recorded with log_every=0, or "
            "killed before its first episode was flushed"
        )
    annotations = {logged.log_time: logged.message for logged in run.get(FOA_TOPIC, [])}
    steps = {logged.log_time: logged.message for logged in run.get(STEP_TOPIC, [])}
    writer, size, written = None, None, path
    try:
        for logged in images:
            image = cv2.imdecode(np.frombuffer(logged.message.data, np.uint8), cv2.IMREAD_COLOR)
            frame = draw_frame(
                image, annotations.get(logged.log_time), steps.get(logged.log_time), scale
            )
            if writer is None:
                size = (frame.shape[1], frame.shape[0])
                writer, written = _open_writer(path, fps, size)
            if (frame.shape[1], frame.shape[0]) != size:
                frame = cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
            writer.write(frame)
    finally:
        if writer is not None:
            writer.release()
    return written, len(images)


def recorded_paths(run: RunLog) -> dict[tuple, list]:
    """``{(phase, phase kind, episode): [(x, y, step message), ...]}``: the robot's pose at each
    step recorded in full (``/tf`` and ``/agent/step`` share their log times)."""
    steps = {logged.log_time: logged.message for logged in run.get(STEP_TOPIC, [])}
    paths: dict[tuple, list] = {}
    for logged in run.get(TF_TOPIC, []):
        step = steps.get(logged.log_time)
        if step is not None:
            where = logged.message.translation
            paths.setdefault((step["phase"], step["phase_kind"], step["episode"]), []).append(
                (where.x, where.y, step)
            )
    return paths


def _draw_scene(axes, scene) -> None:
    """The world-frame entities of a ``/arena`` scene from above: a rectangle per cube at its
    yaw, textured ones (white) in outline, the goal and any other box named."""
    from matplotlib.patches import Rectangle

    for entity in scene.entities:
        if entity.frame_id != WORLD_FRAME or entity.id == "floor":
            continue
        for cube in entity.cubes:
            pose, size, colour = cube.pose, cube.size, cube.color
            yaw = math.degrees(2 * math.atan2(pose.orientation.z, pose.orientation.w))
            textured = (colour.r, colour.g, colour.b) == (1, 1, 1)
            axes.add_patch(Rectangle(
                (pose.position.x - size.x / 2, pose.position.y - size.y / 2), size.x, size.y,
                angle=yaw, rotation_point="center", facecolor="none" if textured else
                (colour.r, colour.g, colour.b), edgecolor="0.3", hatch="//" if entity.id == "goal" else None,
                lw=0.8, zorder=1,
            ))
            if not entity.id.startswith(("wall", "goal_poster")):
                axes.text(pose.position.x, pose.position.y, entity.id, ha="center", va="center",
                          fontsize=8, zorder=3, bbox={"fc": "white", "ec": "none", "alpha": 0.7, "pad": 1})


def draw_map(run: RunLog, path: Path) -> Path:
    """The arena as the log's first ``/arena`` scene holds it, from above, with the robot's
    path in each episode recorded in full: the first phase's and the last's, a pose a
    decision, the last one marked by how the episode ended (green dot: the goal reached;
    red cross: a collision; grey square: cut by the step limit)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = run.messages(ARENA_TOPIC)
    paths = recorded_paths(run)
    if not scenes or not paths:
        raise ValueError(
            "the run has no arena scene or no recorded poses (/arena, /tf): --map needs an "
            "e-puck run's log recorded with --log-every >= 1"
        )
    phases = sorted({key[0] for key in paths})
    shown = [phases[0], phases[-1]] if len(phases) > 1 else phases
    figure, panels = plt.subplots(1, len(shown), figsize=(5 * len(shown), 5.3), squeeze=False)
    for axes, phase in zip(panels[0], shown, strict=True):
        _draw_scene(axes, scenes[0])
        episodes = [(key, points) for key, points in sorted(paths.items()) if key[0] == phase]
        reached = 0
        for _, points in episodes:
            xs, ys = [p[0] for p in points], [p[1] for p in points]
            last = points[-1][2]
            goal = last["terminated"] and last["reward"] > 0
            reached += goal
            axes.plot(xs, ys, lw=0.8, alpha=0.6, color="tab:blue", zorder=2)
            axes.plot(xs[:1], ys[:1], "o", ms=3, color="tab:blue", zorder=2)
            end = ("o", "tab:green") if goal else ("x", "tab:red") if last["terminated"] else ("s", "0.5")
            axes.plot(xs[-1:], ys[-1:], end[0], ms=5, color=end[1], zorder=3)
        kind = episodes[0][0][1]
        axes.set_title(f"phase {phase} ({kind}): {len(episodes)} recorded episodes, "
                       f"{reached} reached the goal", fontsize=9)
        axes.set_aspect("equal")
        axes.set_xlim(-0.38, 0.38)
        axes.set_ylim(-0.38, 0.38)
        axes.set_xlabel("x (m, east)")
    panels[0][0].set_ylabel("y (m, north)")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Summarise a recorded Saccade-Tree run (.mcap) and optionally render "
        "its decisions with their scanpaths as a video.",
    )
    parser.add_argument(
        "run", type=Path, metavar="RUN.mcap", help="run log written by McapRecorder"
    )
    parser.add_argument(
        "--video",
        type=Path,
        metavar="OUT.mp4",
        help="render the recorded images with their FOAs to this video "
        "(mp4v; falls back to Motion-JPEG .avi when mp4 cannot be written)",
    )
    parser.add_argument(
        "--sizes",
        action="store_true",
        help="print each topic's bytes per decision recorded in full, per phase",
    )
    parser.add_argument(
        "--map",
        type=Path,
        metavar="OUT.png",
        help="draw the arena from above with the robot's recorded paths, first and last phase",
    )
    parser.add_argument(
        "--fps", type=float, default=4.0, help="video frames per second (default: 4)"
    )
    parser.add_argument(
        "--scale",
        type=int,
        default=2,
        help="enlarge images by this whole factor in the video (default: 2)",
    )
    args = parser.parse_args(argv)
    if not args.run.is_file():
        refuse(f"no run log at {args.run}")
    if not (args.fps > 0 and math.isfinite(args.fps)):
        refuse(f"--fps must be a positive number, got {args.fps}")
    if args.scale < 1:
        refuse(f"--scale must be a whole number >= 1, got {args.scale}")

    for flag, target in (("--video", args.video), ("--map", args.map)):
        folder = None if target is None else target.expanduser().parent
        if folder is not None and (not folder.is_dir() or not os.access(folder, os.W_OK)):
            refuse(f"{flag} {target}: {folder} is not a writable folder")
    try:
        run = read_run(args.run)
    except ValueError as error:
        refuse(error)
    print(summarize(run, args.run))
    if args.sizes:
        print(sizes(run))
    if args.video is not None:
        written, n_frames = render_video(run, args.video, args.fps, args.scale)
        print(f"video: {written} ({n_frames} frames at {args.fps:g} fps)")
    if args.map is not None:
        try:
            print(f"map: {draw_map(run, args.map)}")
        except ValueError as error:
            refuse(error)
    return 0


if __name__ == "__main__":
    sys.exit(main())
