#!/usr/bin/env python
"""Greedy rollouts of a trained e-puck model from seeded start poses, beside a random policy;
in a changed room, beside the same rollouts in the training room.

    python scripts/eval_epuck.py --model runs/epuck/model.json --starts 50 --seed 1000 --summary eval.json
    python scripts/eval_epuck.py --model runs/epuck/model.json --variant NoiseWall --starts 200
    python scripts/eval_epuck.py --model runs/epuck/model.json --wall-image north=my_photo.jpg
    python scripts/eval_epuck.py --ppo runs/ppo_s0/model.zip --variant Dim --starts 200

Reports ``success_rate`` (goal reached), ``collision_rate`` (obstacle or wall
hit), ``mean_steps_to_goal`` (over successful episodes) and the same figures
for a uniformly random policy from the same starts. The rollouts use the task the
model was trained on (turn angle, forward step, episode length), read from
``config.json`` beside the model; without one, ``train_epuck.py``'s defaults.

A changed room (``--variant NAME`` and the room flags, combined freely; docs/variations.md):
the policy runs from the same seeded starts in the training room and in the changed room,
and the command prints both successes (95 % intervals) and the drop. Where the goal or the
obstacle moved, a seed's start is drawn from the changed room's free floor, so it is the
training room's start wherever that one is free in both.

``--ppo DIR/model.zip``: the PPO model that ``epuck_baselines.py --method ppo --save DIR``
saved, acting greedily (deterministic) on the camera frames its run saw (the downscaling and
stacking of ``DIR/summary.json``'s settings), on the default task, which
``epuck_baselines.py`` trains on. Needs the ``sb3`` extra.
"""

from __future__ import annotations

import argparse
import json
import zipfile
from pathlib import Path

from experiments import ppo_baseline, rooms, runkit
from experiments.epuck import EpuckTask, KeepTurning, evaluate, training_task
from experiments.runkit import refuse
from learner import SaccadeTreeAgent


def tree_policy(model: Path):
    """A Saccade-Tree model, its training task and that task's env factory."""
    try:
        agent = SaccadeTreeAgent.load(model)
    except (ValueError, FileNotFoundError) as error:
        refuse(error)
    task = training_task(model)
    return agent, task, task.make_env


def ppo_policy(path: Path):
    """A saved PPO model as a greedy policy, the default task and its env factory, each env
    seen through the camera frames of the model's run (``DIR/summary.json``'s settings)."""
    ppo_baseline.require_sb3()
    summary = path.parent / "summary.json"
    try:
        settings = ppo_baseline.PpoSettings(**json.loads(summary.read_text())["settings"])
    except (OSError, ValueError, KeyError, TypeError) as error:
        refuse(
            f"--ppo {path}: {summary} does not hold the settings of epuck_baselines.py --method ppo "
            f"--save DIR ({error}); give the model.zip of such a run folder"
        )
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    try:
        model = PPO.load(path, device="cpu")
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as error:
        refuse(f"--ppo {path}: not a PPO model stable-baselines3 can load ({error})")
    task = EpuckTask()

    def make_env(**room):
        return ppo_baseline.camera_env(task, settings, room)

    return ppo_baseline.GreedyPpo(model), task, make_env


def figures(result: dict) -> str:
    """A rollouts' success with its 95 % interval, collisions, turn-cycle timeouts and steps."""
    low, high = result["success_interval_95"]
    steps = result["mean_steps_to_goal"]
    return (
        f"success {result['success_rate']:.0%} [{low:.0%}, {high:.0%}]  collision {result['collision_rate']:.0%}  "
        f"timeouts in turn cycles {result['turn_cycle_rate']:.0%}  "
        f"steps to goal {'-' if steps is None else f'{steps:.1f}'}"
    )


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(
        description=__doc__,
        epilog=rooms.variations_table(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--model", type=Path, help="model.json written by train_epuck.py")
    source.add_argument(
        "--ppo",
        type=Path,
        metavar="MODEL_ZIP",
        help="model.zip written by epuck_baselines.py --method ppo --save DIR (the sb3 extra)",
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
    rooms.add_room_arguments(parser)
    args = parser.parse_args(argv)
    if args.starts < 1:
        refuse(f"--starts must be >= 1, got {args.starts}")
    room = rooms.room_options(args)
    policy, task, make_env = tree_policy(args.model) if args.model else ppo_policy(args.ppo)
    print(
        f"task: {task.turn_angle_deg} deg turns, {task.forward_distance} m forward, "
        f"at most {task.max_episode_steps} steps"
    )
    policy = KeepTurning(policy) if args.keep_turning else policy
    result = evaluate(policy, args.starts, args.seed, make_env())
    if room:
        result = compare_rooms(
            result, evaluate(policy, args.starts, args.seed, make_env(**room)), args, room
        )
    else:
        print(
            f"learned{' (keep turning)' if args.keep_turning else ''}: {figures(result)}\n"
            f"random:  success {result['random']['success_rate']:.0%}  collision {result['random']['collision_rate']:.0%}"
        )
    if args.summary:
        runkit.write_summary_file(args.summary, result)
    return result


def compare_rooms(training: dict, changed: dict, args, room: dict) -> dict:
    """Print the successes in the training and the changed room from the same starts and the
    drop; the summary of both."""
    drop = training["success_rate"] - changed["success_rate"]
    last = args.seed + args.starts - 1
    print(
        f"changed room: {rooms.describe_room(args.variant, room)}\n"
        f"training room: {figures(training)}\n"
        f"changed room:  {figures(changed)}\n"
        f"random: success {training['random']['success_rate']:.0%} in the training room, "
        f"{changed['random']['success_rate']:.0%} in the changed room\n"
        f"drop: {100 * drop:.0f} points of success ({training['success_rate']:.0%} -> "
        f"{changed['success_rate']:.0%}) from the same {args.starts} starts (seeds {args.seed}..{last})"
    )
    return {
        "room": {"variant": args.variant, "options": room},
        "training_room": training,
        "changed_room": changed,
        "success_drop": drop,
    }


if __name__ == "__main__":
    main()
