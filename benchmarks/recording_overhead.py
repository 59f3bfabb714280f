"""What full-detail MCAP recording costs the learner: training steps per second with and without.

The real agent (:class:`learner.agent.SaccadeTreeAgent`) learns the same task
twice per round, once without a recorder and once with
:class:`recording.McapRecorder` at ``log_every=1`` (every image JPEG-encoded,
every scanpath, pose, IR reading, step, episode, tree and phase logged). Both
runs use the same seed, the same environment and the same fitted codebook, so
they make exactly the same decisions (checked). The two take turns round after
round (:func:`benchmarks.compare`), and each is summarised by its fastest
round and its median; the CPU time of the process (all threads) is reported
beside the wall clock, since the recorder encodes images on a thread of its
own that can use a second core.

Scenarios, all with 320 x 240 images (the e-puck camera's size, paper section III.E):

- ``gridworld cached``: the paper's 4 x 4 gridworld whose 16 cells show
  natural photos, word cache on (the default). Images recur, FOAs are read
  once, a step is cheap: the hardest case for the 15 % target;
- ``gridworld uncached``: the same with ``cache_size=0``, every FOA read with
  SIFT at every step, as for camera images that never repeat exactly;
- ``e-puck``: :class:`sim.epuck.EpuckServoEnv` with the agent settings of
  ``scripts/train_epuck.py`` and its arena on ``/arena`` (skipped when the
  e-puck environment cannot be built here).

    python -m benchmarks.recording_overhead              # about 5-10 minutes on 2 cores
    python -m benchmarks.recording_overhead --quick      # smoke run
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import cv2
import numpy as np
import skimage.data
from gymnasium.wrappers import TimeLimit

from benchmarks import compare
from learner.agent import SaccadeTreeAgent
from learner.codebook import Codebook
from learner.config import AgentConfig
from recording import McapRecorder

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


class Scenario:
    """One task: makes its environment and trains the agent on it, recording or not."""

    def __init__(self, name, make_env, config: AgentConfig, codebook: Codebook, arena=None):
        self.name = name
        self.make_env = make_env
        self.config = config
        self.codebook = codebook
        self.arena = arena

    def train(self, recording: Path | None) -> int:
        """One ``learn()`` call; returns the training steps made."""
        env = self.make_env()
        agent = SaccadeTreeAgent(self.config)
        recorder = None
        if recording is not None:
            recorder = McapRecorder(
                recording,
                config=self.config,
                log_every=1,
                arena=self.arena,
                allow_overwrite=True,
            )
        try:
            callbacks = [] if recorder is None else [recorder]
            agent.learn(env, callbacks=callbacks, codebook=self.codebook)
        finally:
            if recorder is not None:
                recorder.close()  # writing the footer is part of the cost
            env.close()
        return sum(record["steps"] for record in agent.curve_)


def gridworld_scenarios(episodes: int, iterations: int, seed: int) -> list[Scenario]:
    from sim.gridworld import VisualGridworldEnv

    images = scene_images()
    scenarios = []
    for name, cache_size in (("gridworld cached", 200_000), ("gridworld uncached", 0)):
        # The codebook is given, so one image is enough for learn() to read the image shape.
        config = AgentConfig(
            max_episodes=episodes,
            max_iterations=iterations,
            cache_size=cache_size,
            codebook_images=1,
            seed=seed,
        )
        codebook = Codebook(config.n_codewords, config.codebook_max_descriptors, config.seed)
        codebook.fit(list(images))
        scenarios.append(
            Scenario(
                name,
                lambda: TimeLimit(VisualGridworldEnv(images=images), max_episode_steps=100),
                config,
                codebook,
            )
        )
    return scenarios


def epuck_scenario(episodes: int, iterations: int, seed: int) -> Scenario | str:
    """The e-puck scenario, or why it cannot run here."""
    try:
        from experiments.epuck import EPUCK_AGENT_DEFAULTS, EpuckTask
        from sim.arena import arena_description

        settings = dict(EPUCK_AGENT_DEFAULTS)
        settings.update(max_episodes=episodes, max_iterations=iterations, seed=seed)
        config = AgentConfig(**settings)
        env = EpuckTask().make_env()
        try:  # the codebook from random-walk images, as learn() would fit it
            rng = np.random.default_rng(seed)
            observation, _ = env.reset(seed=seed)
            images = []
            for _ in range(config.codebook_images):
                images.append(observation["image"])
                observation, _, terminated, truncated, _ = env.step(int(rng.integers(3)))
                if terminated or truncated:
                    observation, _ = env.reset()
        finally:
            env.close()
        codebook = Codebook(config.n_codewords, config.codebook_max_descriptors, config.seed)
        codebook.fit(images)
        config = AgentConfig(**{**config.to_dict(), "codebook_images": 1})
        return Scenario("e-puck", EpuckTask().make_env, config, codebook, arena=arena_description())
    except Exception as error:  # another helper's environment: report, do not fail the rest
        return f"{type(error).__name__}: {error}"


def measure(scenario: Scenario, rounds: int, folder: Path) -> dict:
    """Side-by-side timings of one scenario and the size of its recording."""
    path = folder / "run.mcap"
    n_steps = scenario.train(None)  # warm-up, and the step count both variants must match

    def run(recording):
        def train():
            steps = scenario.train(recording)
            if steps != n_steps:
                raise RuntimeError(
                    f"{scenario.name}: a run made {steps} steps instead of {n_steps}; "
                    "recording must not change what the agent does"
                )

        return train

    timings = compare({"plain": (run(None), n_steps), "recorded": (run(path), n_steps)}, rounds)
    return {
        "steps": n_steps,
        **timings,
        "megabytes_per_1000_steps": path.stat().st_size / 1e6 / n_steps * 1000,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--episodes", type=int, default=10, help="gridworld max_episodes a phase (default: 10)"
    )
    parser.add_argument(
        "--epuck-episodes", type=int, default=5, help="e-puck max_episodes a phase (default: 5)"
    )
    parser.add_argument("--iterations", type=int, default=3, help="max_iterations (default: 3)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of each variant (default: 3)")
    parser.add_argument("--seed", type=int, default=0, help="agent seed (default: 0)")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="smoke run: 4 (e-puck 2) episodes, 1 iteration, 1 round",
    )
    args = parser.parse_args()
    if args.quick:
        args.episodes, args.epuck_episodes, args.iterations, args.rounds = 4, 2, 1, 1

    print(
        f"{args.episodes} gridworld / {args.epuck_episodes} e-puck episodes a phase, "
        f"{args.iterations} iterations, seed {args.seed}, "
        f"{args.rounds} rounds; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    scenarios = gridworld_scenarios(args.episodes, args.iterations, args.seed)
    epuck = epuck_scenario(args.epuck_episodes, args.iterations, args.seed)
    if isinstance(epuck, str):
        print(f"e-puck skipped: {epuck}")
    else:
        scenarios.append(epuck)
    header = (
        f"{'scenario':<19} {'steps':>6} {'ms/step plain':>14} {'ms/step recorded':>17} "
        f"{'overhead best':>14} {'median':>7} {'CPU':>7} {'MB/1000 steps':>14}"
    )
    print(header)
    with tempfile.TemporaryDirectory() as folder:
        for scenario in scenarios:
            result = measure(scenario, args.rounds, Path(folder))
            plain, recorded = result["plain"], result["recorded"]
            best = recorded["best"] / plain["best"] - 1
            median = recorded["median"] / plain["median"] - 1
            cpu = recorded["cpu_median"] / plain["cpu_median"] - 1
            verdict = "PASS" if best <= TARGET_OVERHEAD else "FAIL"
            print(
                f"{scenario.name:<19} {result['steps']:>6} {plain['best'] * 1e3:>14.3f} "
                f"{recorded['best'] * 1e3:>17.3f} {best:>14.1%} {median:>7.1%} {cpu:>7.1%} "
                f"{result['megabytes_per_1000_steps']:>14.1f}  "
                f"{verdict} (target: best-round overhead <= {TARGET_OVERHEAD:.0%})"
            )


if __name__ == "__main__":
    main()
