"""How fast is the e-puck environment next to MuJoCo's bare rendering of its camera?

Measures, side by side in one process and interleaved over several rounds (so that a
busy machine slows all of them alike):

- bare render: ``Renderer.update_scene`` + ``render`` of the 320x240 robot camera
  on the arena, nothing else;
- physics: :meth:`sim.epuck.EpuckServoEnv.simulate`, one macro-step of physics and
  IR checks, no image;
- env step: :meth:`~sim.epuck.EpuckServoEnv.step`, physics plus the camera image
  and the info dict;

and reports the median rate of each, and env step / bare render (target >= 60 %).
Random actions, seeded; an episode that ends is reset (resets are not timed)::

    python -m benchmarks.env_speed                   # table
    python -m benchmarks.env_speed --json speed.json # also write the numbers
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from sim.arena import ROBOT_CAMERA
from sim.epuck import EpuckServoEnv
from sim.rendering import import_mujoco

mujoco = import_mujoco()


def time_bare_render(renderer, data, scene_option, calls: int) -> float:
    """Seconds for ``calls`` update_scene + render of the robot camera."""
    start = time.perf_counter()
    for _ in range(calls):
        renderer.update_scene(data, ROBOT_CAMERA, scene_option=scene_option)
        renderer.render()
    return time.perf_counter() - start


def time_env(env: EpuckServoEnv, actions: np.ndarray, render: bool) -> float:
    """Seconds spent in ``step`` (render) or ``simulate`` (physics only) for ``actions``."""
    elapsed = 0.0
    for action in actions:
        start = time.perf_counter()
        if render:
            terminated = env.step(action)[2]
        else:
            terminated = env.simulate(action) is not None
        elapsed += time.perf_counter() - start
        if terminated:
            env.reset()
    return elapsed


def measure(steps: int, rounds: int, seed: int) -> dict:
    """Median rates (per second) of bare render, physics macro-step and env step."""
    env = EpuckServoEnv()
    env.reset(seed=seed)
    renderer = mujoco.Renderer(env.model, 240, 320)
    scene_option = mujoco.MjvOption()
    scene_option.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = False
    rng = np.random.default_rng(seed)
    time_env(env, rng.integers(3, size=20), render=True)  # warm up the GL context
    rates = {"bare_render": [], "physics": [], "env_step": []}
    for _ in range(rounds):
        rates["bare_render"].append(
            steps / time_bare_render(renderer, env.data, scene_option, steps)
        )
        rates["physics"].append(steps / time_env(env, rng.integers(3, size=steps), False))
        rates["env_step"].append(steps / time_env(env, rng.integers(3, size=steps), True))
    renderer.close()
    env.close()
    medians = {name: statistics.median(values) for name, values in rates.items()}
    return {
        "rates_per_second": medians,
        "all_rounds": rates,
        "env_over_bare_render": medians["env_step"] / medians["bare_render"],
        "steps_per_round": steps,
        "rounds": rounds,
        "seed": seed,
        "mujoco_gl": os.environ.get("MUJOCO_GL"),
        "mujoco_version": mujoco.__version__,
        "machine": platform.platform(),
        "cpu_count": os.cpu_count(),
        "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
    }


def print_table(result: dict) -> None:
    rates = result["rates_per_second"]
    labels = {
        "bare_render": "bare render (320x240 robot camera)",
        "physics": "physics macro-step (simulate)",
        "env_step": "env step (physics + image)",
    }
    print(f"{'measure':<38}{'per second':>12}{'ms each':>10}")
    for name, label in labels.items():
        print(f"{label:<38}{rates[name]:>12.0f}{1000 / rates[name]:>10.2f}")
    print(f"env step / bare render: {100 * result['env_over_bare_render']:.0f} % (target >= 60 %)")
    load = result["load_average"]
    if load is not None:
        print(
            f"load average {load[0]:.1f} on {result['cpu_count']} CPUs, MUJOCO_GL={result['mujoco_gl']}"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=300, help="calls per measure per round")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds")
    parser.add_argument("--seed", type=int, default=0, help="seed of starts and actions")
    parser.add_argument("--json", type=Path, help="also write the results to this JSON file")
    arguments = parser.parse_args(argv)
    if arguments.steps < 1 or arguments.rounds < 1:
        parser.error(
            f"--steps and --rounds must be positive, got {arguments.steps} and {arguments.rounds}"
        )
    result = measure(arguments.steps, arguments.rounds, arguments.seed)
    print_table(result)
    if arguments.json is not None:
        arguments.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
