"""Environment and learning throughput (docs/performance.md, 'Environments and learning').

- Environments: random-action steps per second of the 4x4 gridworld and of
  100-object recognition (one step per episode, reset included), and of the
  e-puck (:mod:`sim.epuck`) with its physics alone and MuJoCo's bare render
  of the same 320x240 robot camera, from the e-puck's own
  :mod:`benchmarks.env_speed`.
- Learning: decisions per second inside ``learn()`` and wall time of the
  paper's 4x4 gridworld experiment (Fig. 1, the defaults of
  scripts/train_gridworld.py), of 100-object recognition (one image per object,
  8 candidates, 5 codewords, r = 10) and of a short e-puck run with the
  settings of scripts/train_epuck.py. "Decisions per second" counts the
  decisions of every phase over the whole ``learn()`` call (codebook fitting
  included) and, separately, over the phases after the first one (the steady
  learning rate, without the codebook and the first phase).
- The words a learning decision of the e-puck defaults reads (the 8 x 6 grid of colour
  FOAs, r = 20, on e-puck camera images: the teacher's state): one at a time against one
  batch (:meth:`learner.foa.FoaExtractor.words`), side by side, and the batch against an
  env step.
- The learner's share of a one-worker e-puck ``learn()`` (everything but the env's
  ``step`` and ``reset``, against the env's time), split into the tree fits after the
  tree-update phases (:class:`FitClock`) and the rest: what every decision costs beside its
  env step (the grid, the acting tree, the Q updates, the experience) and the codebook.
- Two workers against one: the main job's command itself (``train_epuck.py
  --max-iterations 3``, whole processes taking turns 1, 2, 2, 1), its training seconds.

Profile one ``learn()`` (cProfile, sorted by own time)::

    python -m benchmarks.learning --profile gridworld
    python -m benchmarks.learning --profile recognition --top 30
    python -m benchmarks.learning --profile epuck
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium
import numpy as np

from benchmarks import batch, check, compare, row, skipped
from benchmarks.memory import PhaseProbe
from experiments.epuck import EPUCK_AGENT_DEFAULTS, EpuckTask
from experiments.train_gridworld import GridworldTask
from learner.events import TREE_UPDATE, Callback

TARGET_GRIDWORLD_SECONDS = 30.0
TARGET_RECOGNITION_SECONDS = 120.0
TARGET_EPUCK_DECISIONS_PER_SECOND = 150.0
#: The main job's command with two workers against one, taking turns (docs/performance.md,
#: 'Workers').
TARGET_EPUCK_TWO_WORKER_SPEEDUP = 1.5
#: The learner's time beside its decisions in an e-puck ``learn()`` (all of it but the env's
#: ``step`` and ``reset`` and the tree fits) against the env's, one process
#: (docs/performance.md, 'The learner against its simulator').
TARGET_EPUCK_LEARNER_SHARE = 0.25
#: Iterations of the main job that the two-worker check runs.
COMMAND_ITERATIONS = 3
WAITS_FOR_CHEAPER_GRID = (
    "a cheaper teacher state: the 48 grid words a learning decision reads (the row 'e-puck grid "
    "in one batch / one env step' above), most of it one L*a*b* conversion of the image "
    "(docs/performance.md, 'The learner against its simulator')")
WAITS_FOR_FITS_BESIDE_ROLLOUTS = (
    "the learning process's own work beside the workers' episodes: its fits and the policy "
    "phases' lockstep leave the workers waiting (not yet isolated; docs/performance.md, 'Workers')")


class EnvClock(gymnasium.Wrapper):
    """The wrapped env's own time: wall seconds spent in its ``step`` and ``reset``, so that
    the rest of a ``learn()`` is the learner's."""

    def __init__(self, env):
        super().__init__(env)
        self.seconds = 0.0

    def step(self, action):
        started = time.perf_counter()
        try:
            return self.env.step(action)
        finally:
            self.seconds += time.perf_counter() - started

    def reset(self, **kwargs):
        started = time.perf_counter()
        try:
            return self.env.reset(**kwargs)
        finally:
            self.seconds += time.perf_counter() - started


class FitClock(Callback):
    """Wall seconds of the tree fits of a one-process ``learn()``: from the last episode of
    each tree-update phase to that phase's end (its strategy's update: the teacher's fit and
    the student's extraction, or the fitted tree, or the refinement)."""

    def __init__(self):
        self.seconds = 0.0
        self.last_episode_end = None

    def on_episode_end(self, event) -> None:
        self.last_episode_end = time.perf_counter()

    def on_phase_end(self, event) -> None:
        if event.phase_kind == TREE_UPDATE and self.last_episode_end is not None:
            self.seconds += time.perf_counter() - self.last_episode_end


def learner_share(wall: float, clock: EnvClock) -> str:
    """The split of a ``learn()`` of ``wall`` seconds on ``clock``'s env, in one line."""
    learner = wall - clock.seconds
    return (f"env step and reset {clock.seconds:.2f} s, the learner (the rest of learn()) "
            f"{learner:.2f} s: {learner / clock.seconds:.0%} of the env's time")


def env_steps_per_second(env, n_steps: int, seed: int = 0) -> float:
    """Random-action steps per second, resets (after an episode end) included."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    started = time.perf_counter()
    for _ in range(n_steps):
        _, _, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
        if terminated or truncated:
            env.reset()
    return n_steps / (time.perf_counter() - started)


def epuck_rates(steps: int, rounds: int) -> dict:
    """E-puck env steps/s, its physics macro-step alone and MuJoCo's bare 320x240 camera render.

    Measured by :func:`benchmarks.env_speed.measure` (the e-puck's own benchmark:
    the three interleaved over ``rounds``, medians reported).
    """
    from benchmarks.env_speed import measure

    return measure(steps, rounds, seed=0)


def grid_words(n_images: int, rounds: int) -> dict:
    """Seconds per image to read the e-puck defaults' fitted grid of colour words (cache off)
    one FOA at a time and in one batch, timed side by side (:func:`benchmarks.compare`)."""
    from learner import AgentConfig
    from learner.colour import ColourCodebook
    from learner.fitted import grid_points
    from learner.foa import FoaExtractor

    config = AgentConfig(**EPUCK_AGENT_DEFAULTS)
    env = EpuckTask().make_env()
    images = [env.reset(seed=seed)[0]["image"] for seed in range(n_images)]
    env.close()
    codebook = ColourCodebook(config.n_codewords, config.radius, seed=0).fit(images)
    extractor = FoaExtractor(codebook, config.radius, config.extractor, cache_size=0)
    height, width = images[0].shape[:2]
    points = grid_points(width, height, config.radius, *config.fitted_grid)
    timings = compare({
        "one at a time": batch([lambda image=image: [extractor.word(image, x, y) for x, y in points]
                                for image in images]),
        "one batch": batch([lambda image=image: extractor.words(image, points) for image in images]),
    }, rounds)
    return {"foas": len(points), **timings}


def timed_learning(agent, env, pool=None) -> dict:
    """``agent.learn(env)`` with a :class:`PhaseProbe` and a :class:`FitClock`: wall time,
    decisions per second and the fits' seconds (meaningful in one process)."""
    probe, fits = PhaseProbe(), FitClock()
    started = time.perf_counter()
    agent.learn(env, callbacks=[probe, fits], pool=pool)
    wall = time.perf_counter() - started
    steps = [record["steps"] for record in agent.curve_]
    phases = probe.phases
    later = (sum(steps[1:]) / (phases[-1]["seconds"] - phases[0]["seconds"])
             if len(phases) > 1 else float("nan"))
    return {
        "wall_seconds": wall,
        "env_seconds": env.seconds if isinstance(env, EnvClock) else None,
        "fit_seconds": fits.seconds,
        "decisions": sum(steps),
        "decisions_per_second": sum(steps) / wall,
        "decisions_per_second_after_first_phase": later,
        "summary": agent.summary(),
        "perception": agent.perception_cost(),
    }


def command_by_workers(iterations: int, pairs: int = 1, quick: bool = False) -> dict:
    """The main job's command, ``train_epuck.py --max-iterations N --workers W`` (the
    defaults otherwise, seed 0, no log), with 1 and 2 workers as whole processes taking turns
    (1, 2, 2, 1 for a pair): the summary's training seconds (the pool's start and the fits
    inside, the final evaluation outside) and the whole process's wall seconds, per run."""
    order = [1, 2, 2, 1] * pairs
    runs = {1: [], 2: []}
    extra = ["--max-episodes", "6", "--phase-eval-starts", "2", "--eval-starts", "2"] if quick else []
    with tempfile.TemporaryDirectory() as folder:
        for index, workers in enumerate(order):
            out = Path(folder) / f"run{index}"
            command = [sys.executable, "-m", "experiments.train_epuck", "--max-iterations", str(iterations),
                       "--workers", str(workers), "--seed", "0", "--quiet", "--no-log", "--out", str(out),
                       *extra]
            started = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True, text=True)
            wall = time.perf_counter() - started
            summary = json.loads((out / "summary.json").read_text())
            runs[workers].append({"training_seconds": summary["training_seconds"], "wall_seconds": wall,
                                  "decisions": summary["decisions"]})
    medians = {w: {key: statistics.median(r[key] for r in runs[w]) for key in ("training_seconds", "wall_seconds")}
               for w in runs}
    return {"iterations": iterations, "runs": runs, "medians": medians,
            "speedup": medians[1]["training_seconds"] / medians[2]["training_seconds"],
            "wall_speedup": medians[1]["wall_seconds"] / medians[2]["wall_seconds"]}


def recognition_agent(**settings):
    """The agent of the recognition runs: 8 candidates, 5 codewords, r = 10, seed 0."""
    from learner import SaccadeTreeAgent

    return SaccadeTreeAgent(seed=0, n_candidates=8, n_codewords=5, radius=10, **settings)


PROFILED = ("gridworld", "recognition", "epuck")


def profile_learning(task: str, top: int = 25) -> str:
    """cProfile of one ``learn()`` on ``task`` (one of :data:`PROFILED`), sorted by own time
    and by cumulative time, after the split of its time between the env and the learner.

    "epuck" is the main job's agent (``EPUCK_AGENT_DEFAULTS``, seed 0) for 2 iterations in
    one process: every part that a worker runs, and the fits, in one profile."""
    from learner import SaccadeTreeAgent
    from sim.recognition import ObjectRecognitionEnv

    if task == "gridworld":
        env, agent = GridworldTask().make_env(), SaccadeTreeAgent(seed=0)
    elif task == "recognition":
        env, agent = ObjectRecognitionEnv(n_objects=100), recognition_agent()
    elif task == "epuck":
        env = EpuckTask().make_env()
        agent = SaccadeTreeAgent(**{**dict(EPUCK_AGENT_DEFAULTS), "max_iterations": 2, "seed": 0})
    else:
        raise ValueError(f"task must be one of {', '.join(PROFILED)}, got {task!r}")
    env = EnvClock(env)
    profiler = cProfile.Profile()
    started, started_cpu = time.perf_counter(), time.process_time()
    profiler.enable()
    agent.learn(env)
    profiler.disable()
    wall, cpu = time.perf_counter() - started, time.process_time() - started_cpu
    stream = io.StringIO()
    stream.write(f"learn() on {task}: {wall:.2f} s wall, {cpu:.2f} s CPU (under the profiler), "
                 f"{sum(r['steps'] for r in agent.curve_)} decisions, {agent.summary()}\n"
                 f"{learner_share(wall, env)} (under the profiler)\n")
    pstats.Stats(profiler, stream=stream).sort_stats("tottime").print_stats(top)
    pstats.Stats(profiler, stream=stream).sort_stats("cumulative").print_stats(top)
    return stream.getvalue()


def recognition_accuracy(agent, env) -> float:
    """Greedy accuracy over every class's first view."""
    right = 0
    for label in range(env.n_classes):
        agent.begin_episode()
        right += agent.act(env.class_images(label)[0]) == label
    return right / env.n_classes


def run(quick: bool = False, epuck_available: bool = True) -> dict:
    """Throughput sections; returns ``{"data", "rows", "checks"}`` for :mod:`benchmarks.run`."""
    from learner import SaccadeTreeAgent
    from sim.recognition import ObjectRecognitionEnv

    n_steps = 500 if quick else 5000
    rows, checks, data = [], [], {}
    gridworld = GridworldTask().make_env()
    n_objects = 10 if quick else 100
    started = time.perf_counter()
    recognition = ObjectRecognitionEnv(n_objects=n_objects)
    data["recognition_env_seconds"] = time.perf_counter() - started
    data["gridworld_steps_per_second"] = env_steps_per_second(gridworld, n_steps)
    data["recognition_steps_per_second"] = env_steps_per_second(recognition, n_steps)
    rows += [
        row("environments", "4x4 gridworld", data["gridworld_steps_per_second"], "steps/s"),
        row("environments", f"recognition, {n_objects} objects", data["recognition_steps_per_second"],
            "steps/s", f"reset + step; building the env took {data['recognition_env_seconds']:.1f} s"),
    ]
    if epuck_available:
        try:
            epuck = epuck_rates(50 if quick else 300, 2 if quick else 5)
        except Exception as error:  # the e-puck env is another helper's work in progress
            rows.append(skipped("environments", "e-puck env", error))
            epuck_available = False
    if epuck_available:
        data["epuck"] = epuck
        rates = epuck["rates_per_second"]
        rows += [
            row("environments", "e-puck env step (physics + 320x240 camera image)", rates["env_step"], "steps/s"),
            row("environments", "e-puck physics macro-step alone (simulate)", rates["physics"], "steps/s"),
            row("environments", "e-puck: bare mujoco.Renderer, 320x240 robot camera", rates["bare_render"],
                "frames/s", f"env step / bare render = {epuck['env_over_bare_render']:.2f}"),
        ]

    quick_settings = {"max_episodes": 20, "max_iterations": 3} if quick else {}
    grid = timed_learning(SaccadeTreeAgent(seed=0, **quick_settings), gridworld)
    data["gridworld_learning"] = grid
    rows.append(row("learning", "4x4 gridworld (Fig. 1) learn()", grid["wall_seconds"], "s",
                    f"{grid['decisions']} decisions, {grid['decisions_per_second']:.0f}/s overall, "
                    f"{grid['decisions_per_second_after_first_phase']:.0f}/s after phase 1; "
                    f"{grid['summary']['n_states']} states"))
    if not quick:
        checks.append(check("4x4 gridworld learn() wall time (s)", grid["wall_seconds"],
                            f"< {TARGET_GRIDWORLD_SECONDS:.0f}", grid["wall_seconds"] < TARGET_GRIDWORLD_SECONDS))
    agent = recognition_agent(**quick_settings)
    rec = timed_learning(agent, recognition)
    rec["accuracy"] = recognition_accuracy(agent, recognition.unwrapped)
    data["recognition_learning"] = rec
    rows.append(row("learning", f"recognition, {n_objects} objects, learn()", rec["wall_seconds"], "s",
                    f"{rec['decisions']} decisions, {rec['decisions_per_second']:.0f}/s; "
                    f"{rec['summary']['n_states']} states, greedy accuracy {rec['accuracy']:.2f}"))
    if not quick:
        checks.append(check("100-object recognition learn() wall time (s)", rec["wall_seconds"],
                            f"< {TARGET_RECOGNITION_SECONDS:.0f}",
                            rec["wall_seconds"] < TARGET_RECOGNITION_SECONDS))
    if epuck_available:
        grid = grid_words(5 if quick else 20, 3 if quick else 7)
        data["epuck_grid_words"] = grid
        for name in ("one at a time", "one batch"):
            rows.append(row("learning", f"e-puck grid: {grid['foas']} colour words, {name}",
                            grid[name]["median"] * 1e3, "ms", "a camera image, cache off"))
        step_seconds = 1 / epuck["rates_per_second"]["env_step"]
        rows.append(row("learning", "e-puck grid in one batch / one env step", grid["one batch"]["median"] / step_seconds,
                        "", f"one at a time / one batch {grid['one at a time']['median'] / grid['one batch']['median']:.2f}x; "
                        "both are mostly the same L*a*b* conversion"))
        settings = {**dict(EPUCK_AGENT_DEFAULTS), "max_episodes": 3 if quick else 100,
                    "max_iterations": 1 if quick else 2}
        env = EnvClock(EpuckTask().make_env())
        try:
            alone = timed_learning(SaccadeTreeAgent(**{**settings, "workers": 1}), env)
        except Exception as error:
            rows.append(skipped("learning", "e-puck learn()", error))
            return {"data": data, "rows": rows, "checks": checks}
        finally:
            env.close()
        data["epuck_learning"] = {**alone, "settings": settings}
        rate = alone["decisions_per_second_after_first_phase"]
        rows.append(row("learning", "e-puck learn() (train_epuck settings, short), 1 worker",
                        alone["wall_seconds"], "s",
                        f"{alone['decisions']} decisions, {alone['decisions_per_second']:.0f}/s overall, "
                        f"{rate:.0f}/s after phase 1"))
        checks.append(check("e-puck decisions/s in learn() after the first phase, 1 worker", rate,
                            f">= {TARGET_EPUCK_DECISIONS_PER_SECOND:.0f}",
                            rate >= TARGET_EPUCK_DECISIONS_PER_SECOND))
        env_seconds, fits = alone["env_seconds"], alone["fit_seconds"]
        beside = alone["wall_seconds"] - env_seconds - fits
        data["epuck_learner_share"] = {"beside_decisions": beside / env_seconds, "fits": fits / env_seconds}
        rows.append(row("learning", "e-puck learn(), 1 worker: the tree fits / the env's time", fits / env_seconds,
                        "", f"fits {fits:.2f} s, env step and reset {env_seconds:.2f} s"))
        checks.append(check("e-puck learn(), 1 worker: the learner beside its decisions (all but the fits) "
                            "/ the env's time", beside / env_seconds,
                            f"<= {TARGET_EPUCK_LEARNER_SHARE}", beside / env_seconds <= TARGET_EPUCK_LEARNER_SHARE,
                            waits_for=WAITS_FOR_CHEAPER_GRID))
        try:
            by_workers = command_by_workers(1 if quick else COMMAND_ITERATIONS, quick=quick)
        except (subprocess.CalledProcessError, OSError, KeyError, ValueError) as error:
            rows.append(skipped("learning", "train_epuck.py with 1 and 2 workers", error))
            return {"data": data, "rows": rows, "checks": checks}
        data["epuck_command_by_workers"] = by_workers
        for workers, median in by_workers["medians"].items():
            rows.append(row("learning", f"train_epuck.py --max-iterations {by_workers['iterations']} "
                            f"--workers {workers}: training", median["training_seconds"], "s",
                            f"whole command {median['wall_seconds']:.1f} s (median of "
                            f"{len(by_workers['runs'][workers])}, taking turns)"))
        if not quick:
            speedup = by_workers["speedup"]
            checks.append(check("train_epuck.py training seconds, 1 worker / 2 workers (taking turns)", speedup,
                                f">= {TARGET_EPUCK_TWO_WORKER_SPEEDUP}", speedup >= TARGET_EPUCK_TWO_WORKER_SPEEDUP,
                                waits_for=WAITS_FOR_FITS_BESIDE_ROLLOUTS))
    return {"data": data, "rows": rows, "checks": checks}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Profile one learn() with cProfile.")
    parser.add_argument("--profile", choices=PROFILED, required=True)
    parser.add_argument("--top", type=int, default=25, help="functions to list (default 25)")
    args = parser.parse_args(argv)
    print(profile_learning(args.profile, args.top))


if __name__ == "__main__":
    main()
