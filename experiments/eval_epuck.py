#!/usr/bin/env python
"""Greedy rollouts of a trained e-puck model from seeded start poses, beside a random policy.

    python scripts/eval_epuck.py --model runs/epuck/model.json --starts 50 --seed 1000 --summary eval.json

Reports ``success_rate`` (goal reached), ``collision_rate`` (obstacle or wall
hit), ``mean_steps_to_goal`` (over successful episodes) and the same figures
for a uniformly random policy from the same starts. The rollouts use the task the
model was trained on (turn angle, forward step, episode length), read from
``config.json`` beside the model; without one, ``train_epuck.py``'s defaults.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from experiments import runkit
from experiments.epuck import KeepTurning, evaluate, training_task
from experiments.runkit import refuse
from learner import SaccadeTreeAgent


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--model", type=Path, required=True, help="model.json written by train_epuck.py"
    )
    parser.add_argument(
        "--starts", type=int, default=50, help="number of seeded start poses (default: 50)"
    )
    parser.add_argument(
        "--seed", type=int, default=1000, help="seed of the first start pose (default: 1000)"
    )
    parser.add_argument("--summary", type=Path, default=None, help="write the figures as JSON here")
    parser.add_argument(
        "--keep-turning",
        action="store_true",
        help="diagnostic: a turn that would undo the previous turn repeats it instead "
        "(measures how much of the failure is turn-left/turn-right cycles)",
    )
    args = parser.parse_args(argv)
    if args.starts < 1:
        refuse(f"--starts must be >= 1, got {args.starts}")
    try:
        agent = SaccadeTreeAgent.load(args.model)
    except (ValueError, FileNotFoundError) as error:
        refuse(error)
    task = training_task(args.model)
    print(
        f"task: {task.turn_angle_deg} deg turns, {task.forward_distance} m forward, "
        f"at most {task.max_episode_steps} steps"
    )
    policy = KeepTurning(agent) if args.keep_turning else agent
    result = evaluate(policy, args.starts, args.seed, task.make_env())
    print(
        f"learned{' (keep turning)' if args.keep_turning else ''}: "
        f"success {result['success_rate']:.0%}  collision {result['collision_rate']:.0%}  "
        f"timeouts in turn cycles {result['turn_cycle_rate']:.0%}  "
        f"steps to goal {result['mean_steps_to_goal']}\n"
        f"random:  success {result['random']['success_rate']:.0%}  collision {result['random']['collision_rate']:.0%}"
    )
    if args.summary:
        runkit.write_summary_file(args.summary, result)
    return result


if __name__ == "__main__":
    main()
