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
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import runkit  # noqa: E402  (puts the repository root on the path)

from learner import SaccadeTreeAgent  # noqa: E402
from learner.evaluation import greedy_rollout  # noqa: E402
from sim.epuck import TURN_LEFT, TURN_RIGHT  # noqa: E402


class RandomPolicy:
    """Uniformly random actions: the baseline beside the learned policy."""

    def __init__(self, n_actions: int, seed: int):
        self.n_actions, self.rng = n_actions, np.random.default_rng(seed)

    def begin_episode(self):
        pass

    def act(self, observation) -> int:
        return int(self.rng.integers(self.n_actions))


def make_env(max_episode_steps: int = 100, **env_kwargs):
    from gymnasium.wrappers import TimeLimit

    from sim.epuck import EpuckServoEnv

    return TimeLimit(EpuckServoEnv(**env_kwargs), max_episode_steps=max_episode_steps)


class KeepTurning:
    """A diagnostic, not a learner: ``agent``'s greedy policy, except that a turn that would
    undo the turn just made repeats that turn instead (docs/epuck.md: it measures how
    much of a policy's failure is two-step turn-left/turn-right cycles)."""

    def __init__(self, agent):
        self.agent, self.last = agent, None

    def begin_episode(self) -> None:
        self.agent.begin_episode()
        self.last = None

    def act(self, observation) -> int:
        action = self.agent.act(observation)
        if {action, self.last} == {TURN_LEFT, TURN_RIGHT}:
            action = self.last
        self.last = action
        return action


def ends_in_turn_cycle(actions, length: int = 8) -> bool:
    """The last ``length`` actions alternate turn-left and turn-right."""
    tail = actions[-length:]
    return len(tail) == length and all(
        {a, b} == {TURN_LEFT, TURN_RIGHT} for a, b in zip(tail, tail[1:], strict=False)
    )


def rates(policy, env, starts: int, seed: int) -> dict:
    """Greedy rollouts of ``policy`` from ``starts`` poses seeded ``seed, seed+1, ...``."""
    rollouts = [greedy_rollout(policy, env, seed=seed + i, max_steps=10_000) for i in range(starts)]
    steps = [r.steps for r in rollouts if r.success]
    timeouts = [r for r in rollouts if not (r.success or r.collision)]
    return {
        "success_rate": sum(r.success for r in rollouts) / starts,
        "collision_rate": sum(r.collision for r in rollouts) / starts,
        "timeout_rate": len(timeouts) / starts,
        "turn_cycle_rate": sum(ends_in_turn_cycle(r.actions) for r in timeouts) / starts,
        "mean_steps_to_goal": float(np.mean(steps)) if steps else None,
        "mean_return": float(np.mean([r.episode_return for r in rollouts])),
    }


def evaluate(agent, starts: int, seed: int, env=None) -> dict:
    env = env or make_env()
    learned = rates(agent, env, starts, seed)
    random = rates(RandomPolicy(env.action_space.n, seed), env, starts, seed)
    return {**learned, "starts": starts, "seed": seed, "random": random}


def training_task(model: Path):
    """The task the model was trained on: ``config.json`` of its run folder, else the defaults.

    Rollouts must use the training's turn angle, forward step and episode length;
    train_epuck.py writes them under ``"task"`` in the run folder's ``config.json``.
    """
    from train_epuck import EpuckTask  # here: train_epuck imports this module

    config = model.parent / "config.json"
    if not config.exists():
        return EpuckTask()
    try:
        settings = json.loads(config.read_text())["task"]
        return EpuckTask(**settings)
    except (ValueError, KeyError, TypeError) as error:
        raise SystemExit(
            f"error: {config} does not hold train_epuck.py's task settings ({error}); "
            "move the model out of that folder to evaluate it on the default task"
        ) from error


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
        raise SystemExit(f"error: --starts must be >= 1, got {args.starts}")
    try:
        agent = SaccadeTreeAgent.load(args.model)
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(f"error: {error}") from error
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
