"""What full-detail MCAP recording costs the learner: training steps per second with and without.

The real agent (:class:`learner.agent.SaccadeTreeAgent`) learns the paper's
4 x 4 visual gridworld whose 16 cells show natural 320 x 240 images (the
e-puck camera's size, SPEC.md 4), once without a recorder and once with
:class:`recording.McapRecorder` at ``log_every=1`` (every image JPEG-encoded,
every scanpath, step, episode, tree and phase logged). Both runs use the same
seed, the same environment and the same fitted codebook, so they make exactly
the same decisions; the runs alternate ``--repeats`` times and the median time
per training step of each is compared. Codebook fitting is outside the timing.

Two costs are printed: wall-clock time per step (what a user waits; the
recorder's encoder thread can run on a second core) and the process's CPU time
per step (all threads: the work added, less sensitive to other load on the
machine).

Two perception settings are measured:

- ``cached``: the word cache on (the default); gridworld images recur, so FOAs
  are read once and a step is cheap: the hardest case for the 15 % target;
- ``uncached``: ``cache_size=0``, every FOA read with SIFT at every step, as
  for camera images that never repeat exactly (the e-puck).

Rendering and physics, which a MuJoCo environment adds to every step, are not
in these steps, so the real e-puck overhead is smaller than either ratio.

    python benchmarks/recording_overhead.py --repeats 3
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import skimage.data
from gymnasium.wrappers import TimeLimit

from learner.agent import SaccadeTreeAgent
from learner.codebook import Codebook
from learner.config import AgentConfig
from recording import McapRecorder
from sim.gridworld import VisualGridworldEnv

TARGET_OVERHEAD = 0.15
WIDTH, HEIGHT = 320, 240
_SOURCES = (
    "astronaut",
    "coffee",
    "chelsea",
    "rocket",
    "hubble_deep_field",
    "immunohistochemistry",
    "retina",
)


def scene_images(n_images: int = 16) -> np.ndarray:
    """``n_images`` distinct 320 x 240 RGB crops of scikit-image's bundled photos."""
    crops = []
    for index in range(n_images):
        source = getattr(skimage.data, _SOURCES[index % len(_SOURCES)])()
        height, width = source.shape[:2]
        scale = max(WIDTH / width, HEIGHT / height) * (1.0 + 0.5 * (index // len(_SOURCES)))
        resized = cv2.resize(
            source, (round(width * scale), round(height * scale)), interpolation=cv2.INTER_AREA
        )
        top = (resized.shape[0] - HEIGHT) // 2
        left = (resized.shape[1] - WIDTH) // 2
        crops.append(resized[top : top + HEIGHT, left : left + WIDTH])
    return np.stack(crops)


def train(
    images: np.ndarray, config: AgentConfig, codebook: Codebook, recording: Path | None
) -> tuple[float, float, int]:
    """Wall and CPU seconds spent in ``learn`` and the training steps made.

    Records to ``recording`` when given.
    """
    env = TimeLimit(VisualGridworldEnv(images=images), max_episode_steps=100)
    agent = SaccadeTreeAgent(config)
    recorder = (
        None
        if recording is None
        else McapRecorder(recording, config=config, log_every=1, allow_overwrite=True)
    )
    try:
        started, started_cpu = time.perf_counter(), time.process_time()
        agent.learn(env, callbacks=[] if recorder is None else [recorder], codebook=codebook)
        if recorder is not None:
            recorder.close()  # writing the footer is part of the cost
        seconds, cpu_seconds = time.perf_counter() - started, time.process_time() - started_cpu
    finally:
        if recorder is not None:
            recorder.close()
    return seconds, cpu_seconds, sum(record["steps"] for record in agent.curve_)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--episodes", type=int, default=20, help="max_episodes per phase (default: 20)"
    )
    parser.add_argument("--iterations", type=int, default=3, help="max_iterations (default: 3)")
    parser.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="alternating runs of each variant; medians are compared (default: 3)",
    )
    parser.add_argument("--seed", type=int, default=0, help="agent seed (default: 0)")
    args = parser.parse_args()

    images = scene_images()
    print(
        f"4x4 gridworld, {len(images)} natural {WIDTH}x{HEIGHT} images; "
        f"{args.episodes} episodes a phase, {args.iterations} iterations, seed {args.seed}"
    )
    print(
        f"{'perception':<10} {'steps':>6} {'steps/s plain':>14} {'steps/s recorded':>17} "
        f"{'wall overhead':>14} {'CPU ms/step plain':>18} {'CPU ms/step recorded':>21} "
        f"{'CPU overhead':>13} {'MB/1000 steps':>14}"
    )
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "run.mcap"
        for name, cache_size in (("cached", 200_000), ("uncached", 0)):
            config = AgentConfig(
                max_episodes=args.episodes,
                max_iterations=args.iterations,
                cache_size=cache_size,
                seed=args.seed,
            )
            codebook = Codebook(config.n_codewords, config.codebook_max_descriptors, config.seed)
            codebook.fit(list(images))
            times: dict[str, list[tuple[float, float]]] = {"plain": [], "recorded": []}
            steps = set()
            for _ in range(args.repeats):
                for variant, recording in (("plain", None), ("recorded", path)):
                    seconds, cpu_seconds, n_steps = train(images, config, codebook, recording)
                    times[variant].append((seconds / n_steps, cpu_seconds / n_steps))
                    steps.add(n_steps)
            if len(steps) != 1:
                raise RuntimeError(
                    f"runs made different numbers of steps {sorted(steps)}: "
                    "recording must not change what the agent does"
                )
            (n_steps,) = steps
            plain_wall, plain_cpu = (
                statistics.median(t) for t in zip(*times["plain"], strict=True)
            )
            recorded_wall, recorded_cpu = (
                statistics.median(t) for t in zip(*times["recorded"], strict=True)
            )
            wall_overhead = recorded_wall / plain_wall - 1
            cpu_overhead = recorded_cpu / plain_cpu - 1
            megabytes = path.stat().st_size / 1e6 / n_steps * 1000
            print(
                f"{name:<10} {n_steps:>6} {1 / plain_wall:>14.0f} {1 / recorded_wall:>17.0f} "
                f"{wall_overhead:>14.1%} {plain_cpu * 1e3:>18.3f} {recorded_cpu * 1e3:>21.3f} "
                f"{cpu_overhead:>13.1%} {megabytes:>14.1f}"
                + (
                    ""
                    if wall_overhead <= TARGET_OVERHEAD
                    else f"  (wall time above the {TARGET_OVERHEAD:.0%} target)"
                )
            )


if __name__ == "__main__":
    main()
