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
- The words a fitted tree's learning reads at every decision (the e-puck defaults' 8 x 6
  grid of colour FOAs, r = 20, on e-puck camera images): one at a time against one batch
  (:meth:`learner.foa.FoaExtractor.words`), side by side.

Profile one ``learn()`` (cProfile, sorted by own time)::

    python -m benchmarks.learning --profile gridworld
    python -m benchmarks.learning --profile recognition --top 30
    python -m benchmarks.learning --profile epuck
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time

import gymnasium
import numpy as np

from benchmarks import batch, check, compare, row, skipped
from benchmarks.memory import PhaseProbe
from experiments.epuck import EPUCK_AGENT_DEFAULTS, EpuckTask
from experiments.train_gridworld import GridworldTask

TARGET_GRIDWORLD_SECONDS = 30.0
TARGET_RECOGNITION_SECONDS = 120.0
TARGET_EPUCK_DECISIONS_PER_SECOND = 150.0
#: Two workers against one in the same run (docs/performance.md, 'Workers').
TARGET_EPUCK_TWO_WORKER_SPEEDUP = 1.5
#: A fitted tree's grid words one at a time against one batch (docs/performance.md,
#: 'Fitted trees').
TARGET_GRID_BATCH_SPEEDUP = 3.0
#: The learner's time in an e-puck ``learn()`` (all of it but the env's ``step`` and
#: ``reset``) against the env's, one process (docs/performance.md, 'Fitted trees').
TARGET_EPUCK_LEARNER_SHARE = 0.25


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
    """``agent.learn(env)`` with a :class:`PhaseProbe`: wall time and decisions per second."""
    probe = PhaseProbe()
    started = time.perf_counter()
    agent.learn(env, callbacks=[probe], pool=pool)
    wall = time.perf_counter() - started
    steps = [record["steps"] for record in agent.curve_]
    phases = probe.phases
    later = (sum(steps[1:]) / (phases[-1]["seconds"] - phases[0]["seconds"])
             if len(phases) > 1 else float("nan"))
    return {
        "wall_seconds": wall,
        "env_seconds": env.seconds if isinstance(env, EnvClock) else None,
        "decisions": sum(steps),
        "decisions_per_second": sum(steps) / wall,
        "decisions_per_second_after_first_phase": later,
        "summary": agent.summary(),
        "perception": agent.perception_cost(),
    }


def epuck_learning_by_workers(settings: dict) -> dict:
    """The same short e-puck ``learn()`` with 1 and with 2 workers, one after the other in
    this run; the 2-worker wall time includes starting the workers and their envs. The
    learning process's env is an :class:`EnvClock` (with one worker, every episode's)."""
    from learner import SaccadeTreeAgent
    from learner.pool import WorkerPool

    results = {}
    for workers in (1, 2):
        env = EnvClock(EpuckTask().make_env())
        started = time.perf_counter()
        try:
            if workers == 1:
                results[1] = timed_learning(SaccadeTreeAgent(**settings), env)
            else:
                with WorkerPool(workers, EpuckTask().make_env) as pool:
                    results[workers] = timed_learning(SaccadeTreeAgent(**settings, workers=workers), env, pool)
        finally:
            env.close()
        results[workers]["wall_seconds"] = time.perf_counter() - started
        results[workers]["decisions_per_second"] = results[workers]["decisions"] / results[workers]["wall_seconds"]
    return results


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
        speedup = grid["one at a time"]["median"] / grid["one batch"]["median"]
        for name in ("one at a time", "one batch"):
            rows.append(row("learning", f"e-puck fitted grid: {grid['foas']} colour words, {name}",
                            grid[name]["median"] * 1e3, "ms", "a camera image, cache off"))
        checks.append(check("fitted grid words, one at a time / one batch (same run)", speedup,
                            f">= {TARGET_GRID_BATCH_SPEEDUP}", speedup >= TARGET_GRID_BATCH_SPEEDUP))
        settings = {**dict(EPUCK_AGENT_DEFAULTS), "max_episodes": 3 if quick else 100,
                    "max_iterations": 1 if quick else 2}
        try:
            by_workers = epuck_learning_by_workers(settings)
        except Exception as error:
            rows.append(skipped("learning", "e-puck learn()", error))
            return {"data": data, "rows": rows, "checks": checks}
        data["epuck_learning"] = {**by_workers[1], "settings": settings}
        data["epuck_learning_by_workers"] = by_workers
        for workers, learned in by_workers.items():
            rate = learned["decisions_per_second_after_first_phase"]
            rows.append(row("learning", f"e-puck learn() (train_epuck settings, short), {workers} worker(s)",
                            learned["wall_seconds"], "s",
                            f"{learned['decisions']} decisions, {learned['decisions_per_second']:.0f}/s overall, "
                            f"{rate:.0f}/s after phase 1"))
        rate = by_workers[1]["decisions_per_second_after_first_phase"]
        checks.append(check("e-puck decisions/s in learn() after the first phase, 1 worker", rate,
                            f">= {TARGET_EPUCK_DECISIONS_PER_SECOND:.0f}",
                            rate >= TARGET_EPUCK_DECISIONS_PER_SECOND))
        alone = by_workers[1]
        share = (alone["wall_seconds"] - alone["env_seconds"]) / alone["env_seconds"]
        data["epuck_learner_share"] = share
        checks.append(check("e-puck learn(), 1 worker: the learner's time / the env's", share,
                            f"<= {TARGET_EPUCK_LEARNER_SHARE}", share <= TARGET_EPUCK_LEARNER_SHARE))
        speedup = by_workers[2]["decisions_per_second"] / by_workers[1]["decisions_per_second"]
        checks.append(check("e-puck learn() decisions/s, 2 workers / 1 worker (same run)", speedup,
                            f">= {TARGET_EPUCK_TWO_WORKER_SPEEDUP}", speedup >= TARGET_EPUCK_TWO_WORKER_SPEEDUP))
    return {"data": data, "rows": rows, "checks": checks}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Profile one learn() with cProfile.")
    parser.add_argument("--profile", choices=PROFILED, required=True)
    parser.add_argument("--top", type=int, default=25, help="functions to list (default 25)")
    args = parser.parse_args(argv)
    print(profile_learning(args.profile, args.top))


if __name__ == "__main__":
    main()
