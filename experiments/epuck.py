"""The e-puck servoing task shared by training, evaluation, baselines and pictures.

The agent's e-puck defaults, the task (episode length, turn, forward step, cost of
time, held-out and validation starts; docs/epuck.md explains each value), the env
factory, and greedy evaluation from seeded starts beside a random policy.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import binomtest

from experiments.runkit import refuse
from learner.parallel import greedy_rollouts
from sim.arena import WALL_STYLES
from sim.epuck import TURN_LEFT, TURN_RIGHT

#: The e-puck's settings where they differ from the gridworld's (docs/epuck.md, 'Training',
#: explains them): on colour words, values from an extra-trees teacher and one multiway tree
#: extracted to act (docs/log/epuck.md, row CA); ``tree_fitting="fitted-q"`` is row BM's. The incremental tree's own
#: settings (q, the split test, settling) stay those its rows were measured with, for runs
#: with ``tree_fitting="incremental"``.
EPUCK_AGENT_DEFAULTS = {
    "extractor": "colour",
    "radius": 20,
    "n_codewords": 8,
    "history_depth": 1,
    "n_past_candidates": 8,
    "max_episodes": 200,
    "max_iterations": 20,
    "discount": 0.95,
    "epsilon": 0.2,
    "update_epsilon": 0.5,
    "tree_fitting": "teacher-student",
    "fitted_leaves": 1000,
    "fitted_lambda": 0.8,
    "codebook_images": 60,
    # used by tree_fitting="incremental" only
    "n_candidates": 16,
    "learning_rate": 0.3,
    "mem_threshold": 20,
    "aliasing_threshold": 0.01,
    "max_p_value": 0.001,
    "split_by_significance": True,
    "settle_tolerance": 0.05,
    "max_settle_phases": 3,
}


@dataclass(frozen=True)
class EpuckTask:
    """The servoing task (sim/epuck.py)."""

    max_episode_steps: int = 40
    """Decisions per episode before it is cut off."""
    turn_angle_deg: float = 30.0
    """Yaw change of a turn macro-step, degrees."""
    forward_distance: float = 0.08
    """Travel of a forward macro-step, metres."""
    step_reward: float = -0.01
    """Reward of a step that hits nothing: the cost of time (0 or negative)."""
    eval_starts: int = 200
    """Held-out start poses for the final greedy evaluation (200: a success rate's 95 % interval
    is then at most about +-7 points wide)."""
    eval_seed: int = 1000
    """Seed of the first held-out start pose (training never uses these seeds)."""
    phase_eval_starts: int = 100
    """Start poses of the greedy evaluation after every policy phase (0: none), by which
    ``keep_best`` chooses the kept model (100: docs/log/epuck.md, row BM; 20 before it)."""
    phase_eval_seed: int = 2000
    """Seed of the first of those starts (neither training nor the final evaluation uses them)."""
    keep_best: bool = False
    """Keep, as model.json, the policy phase's model that did best on those starts (a
    validation set; ties go to the later phase) instead of the last one. Off by default:
    then the validation rollouts choose nothing (a learning curve only) and the env steps
    a comparison counts are the learning's alone; with it, they count too."""
    walls: str = "photos"
    """What the arena's walls show: "photos" (one photo per wall) or "mosaic" (12 x 4
    distinct natural-image tiles per wall, each with its own colour gain; docs/epuck.md)."""

    def __post_init__(self):
        for name, low in (("max_episode_steps", 1), ("eval_starts", 1), ("phase_eval_starts", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < low:
                raise ValueError(f"{name} must be a whole number >= {low}, got {value!r}")
        if not 0 < self.turn_angle_deg <= 180:
            raise ValueError(f"turn_angle_deg must lie in (0, 180], got {self.turn_angle_deg!r}")
        if not 0 < self.forward_distance <= 0.25:
            raise ValueError(f"forward_distance must lie in (0, 0.25] m, got {self.forward_distance!r}")
        if not -1 <= self.step_reward <= 0:
            raise ValueError(f"step_reward must lie in [-1, 0], got {self.step_reward!r}")
        if self.walls not in WALL_STYLES:
            raise ValueError(f"walls must be one of {WALL_STYLES}, got {self.walls!r}")
        held_out = range(self.eval_seed, self.eval_seed + self.eval_starts)
        validation = range(self.phase_eval_seed, self.phase_eval_seed + self.phase_eval_starts)
        if validation and held_out and max(held_out[0], validation[0]) <= min(held_out[-1], validation[-1]):
            raise ValueError(
                f"the validation starts (seeds {validation[0]}..{validation[-1]}) overlap the held-out "
                f"starts ({held_out[0]}..{held_out[-1]}); move phase_eval_seed or eval_seed"
            )

    def make_env(self, **room):
        """The servoing env with this task's turn, forward step, cost of time, step limit and walls,
        in the training room or, with ``room``, in a room changed by those ``EpuckServoEnv``
        keyword arguments (``sim.arena.ArenaVariation``'s fields, e.g. a named variation's
        ``options``; docs/variations.md).

        ``gymnasium.make`` of the registered ``SaccadeTree/EpuckServo-v0`` (sim/registration.py,
        whose settings are the default task's), with every setting of this task passed.
        """
        import gymnasium

        from sim.registration import EPUCK_ID

        return gymnasium.make(
            EPUCK_ID,
            max_episode_steps=self.max_episode_steps,
            turn_angle=math.radians(self.turn_angle_deg),
            forward_distance=self.forward_distance,
            step_reward=self.step_reward,
            walls=self.walls,
            **room,
        )


class RandomPolicy:
    """Uniformly random actions: the baseline beside the learned policy. Episode ``i`` draws
    from a generator seeded ``(seed, i)``, so that a start's actions do not depend on the
    starts before it (rollouts may run on worker processes: ``at_episode``)."""

    def __init__(self, n_actions: int, seed: int, episode: int = 0):
        self.n_actions, self.seed, self.episode = n_actions, seed, episode
        self.rng = None

    def at_episode(self, episode: int) -> RandomPolicy:
        """This policy as it will be ``episode`` episodes from now."""
        return RandomPolicy(self.n_actions, self.seed, self.episode + episode)

    def begin_episode(self):
        self.rng = np.random.default_rng([self.seed, self.episode])
        self.episode += 1

    def act(self, observation) -> int:
        return int(self.rng.integers(self.n_actions))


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


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a success rate (scipy's ``binomtest``)."""
    if n == 0:
        return 0.0, 1.0
    interval = binomtest(successes, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(interval.low), float(interval.high)


def rates(policy, env, starts: int, seed: int, pool=None) -> dict:
    """Greedy rollouts of ``policy`` from ``starts`` poses seeded ``seed, seed+1, ...`` (on the
    workers of ``pool`` if given: the same figures), with the success rate's 95 % interval."""
    rollouts = greedy_rollouts(policy, env, range(seed, seed + starts), 10_000, pool)
    successes = sum(r.success for r in rollouts)
    steps = [r.steps for r in rollouts if r.success]
    timeouts = [r for r in rollouts if not (r.success or r.collision)]
    return {
        "success_rate": successes / starts,
        "success_interval_95": wilson_interval(successes, starts),
        "collision_rate": sum(r.collision for r in rollouts) / starts,
        "timeout_rate": len(timeouts) / starts,
        "turn_cycle_rate": sum(ends_in_turn_cycle(r.actions) for r in timeouts) / starts,
        "mean_steps_to_goal": float(np.mean(steps)) if steps else None,
        "mean_return": float(np.mean([r.episode_return for r in rollouts])),
        "steps": sum(r.steps for r in rollouts),
        **foas_per_decision(rollouts),
    }


def foas_per_decision(rollouts) -> dict:
    """A saccade tree's FOAs read a decision over ``rollouts``' decisions, of the image and of
    the previous images and in all (empty for a policy that reports none)."""
    read = np.asarray([foas for r in rollouts for foas in r.foas], dtype=float).reshape(-1, 2)
    if not len(read):
        return {}
    now, past = read.mean(axis=0)
    return {"foas_per_decision": float(now + past), "image_foas_per_decision": float(now),
            "past_foas_per_decision": float(past)}


def evaluate(agent, starts: int, seed: int, env=None, pool=None) -> dict:
    env = env or EpuckTask().make_env()
    learned = rates(agent, env, starts, seed, pool)
    random = rates(RandomPolicy(env.action_space.n, seed), env, starts, seed, pool)
    return {**learned, "starts": starts, "seed": seed, "random": random}


def training_task(model: Path):
    """The task the model was trained on: ``config.json`` of its run folder, else the defaults.

    Rollouts must use the training's turn angle, forward step and episode length;
    train_epuck.py writes them under ``"task"`` in the run folder's ``config.json``.
    """
    config = model.parent / "config.json"
    if not config.exists():
        return EpuckTask()
    try:
        settings = json.loads(config.read_text())["task"]
        return EpuckTask(**settings)
    except (ValueError, KeyError, TypeError) as error:
        refuse(
            f"{config} does not hold train_epuck.py's task settings ({error}); "
            "move the model out of that folder to evaluate it on the default task"
        )
