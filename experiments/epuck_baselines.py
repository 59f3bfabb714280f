#!/usr/bin/env python
"""Tabular Q-learning on the e-puck task: what the task needs against what foveal words give.

Two baselines beside Saccade-Tree (``train_epuck.py``), on the same task settings
(``EpuckTask``), learning rate, discount and exploration, and evaluated like it:
greedy rollouts from the held-out start poses, beside a random policy.

- ``pose``: the paper's "traditional RL" (as in Fig. 4) on the e-puck: the state
  is the true pose, binned into cells of ``--cell`` metres and ``--headings``
  heading sectors. It tells whether the task can be learned in this many episodes
  once the agent knows where it is.
- ``words``: the state is the tuple of words at a fixed row of FOAs across the
  image (``--foas``), read as the default Saccade-Tree agent reads them (word kind,
  radius, codebook; ``--extractor`` another word kind). It tells how much the words
  at a few FOAs say about where to go.
- ``ppo``: not tabular: stable-baselines3's PPO (``CnnPolicy``) on the whole camera
  image, downscaled (``experiments/ppo_baseline.py``; the ``sb3`` extra), trained for
  ``--steps`` environment steps: what a user of deep RL would pick.

    python scripts/epuck_baselines.py                       # pose and words, 1000 episodes each
    python scripts/epuck_baselines.py --method ppo --steps 512 --starts 5   # quick PPO
    python scripts/epuck_baselines.py --states pose --episodes 200 --starts 5   # quick
    python scripts/epuck_baselines.py --states pose --episodes 4000 --save oracle.json

``--save`` writes the learned table (``TabularQAgent.save``) with what its states are
(``context``: the kind, the pose cells or the FOAs and word kind, and the task), so
that the audit of a partition (``audit_epuck.py --oracle``) reuses the pose oracle.
With ``--method ppo`` it names a run folder instead: the trained model (``model.zip``),
checkpoints every ``--checkpoint-every`` steps, their curve on the validation starts
(``curve.json``) and ``summary.json`` (``experiments/ppo_baseline.py``)::

    python scripts/epuck_baselines.py --method ppo --seed 0 --save runs/ppo_s0   # a curve

In a changed room (``--variant NAME`` or the room flags, docs/variations.md) every method
learns and is evaluated there; ``--method ppo --from RUN/model.zip`` fine-tunes a saved
PPO model there instead of training a new one (its curve starts with the saved model)::

    python scripts/epuck_baselines.py --method ppo --seed 0 --from runs/ppo_s0/model.zip \
        --variant GoalNorthWest --save runs/ppo_s0_nw
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import gymnasium

from experiments import ppo_baseline, runkit
from experiments.epuck import EPUCK_AGENT_DEFAULTS, EpuckTask, rates
from experiments.rooms import add_room_arguments, describe_room, room_options, variations_table
from learner import AgentConfig
from learner.foa import EXTRACTORS, FoaExtractor, make_codebook
from learner.tabular import TabularQAgent
from sim.arena import ARENA_SIZE, WALL_STYLES

STATES = ("pose", "words", "ppo")
CELL = 0.1
"""Default pose cell side, metres."""
HEADINGS = 12
"""Default heading sectors: one per 30 degree turn."""


class TabularState(gymnasium.Wrapper):
    """Puts ``state_of(observation, info)`` into ``info["state"]`` after every reset and step."""

    def __init__(self, env, state_of):
        super().__init__(env)
        self.state_of = state_of
        self.last_info: dict = {}

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        return observation, self._with_state(observation, info)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        return observation, reward, terminated, truncated, self._with_state(observation, info)

    def _with_state(self, observation, info: dict) -> dict:
        self.last_info = {**info, "state": self.state_of(observation, info)}
        return self.last_info


class GreedyOnState:
    """A learned :class:`TabularQAgent` acting on the state its wrapper last reported."""

    def __init__(self, agent: TabularQAgent, wrapper: TabularState):
        self.agent, self.wrapper = agent, wrapper

    def begin_episode(self) -> None:
        pass

    def act(self, observation) -> int:
        return self.agent.act(self.wrapper.last_info)


def pose_cells(cell: float, headings: int):
    """State function: the pose binned into ``cell``-metre squares and ``headings`` sectors."""
    per_side = math.ceil(ARENA_SIZE / cell)

    def state_of(observation, info):
        x, y, yaw = (float(v) for v in info["pose"])
        column = min(per_side - 1, max(0, int((x + ARENA_SIZE / 2) / cell)))
        row = min(per_side - 1, max(0, int((y + ARENA_SIZE / 2) / cell)))
        sector = round(yaw / (2 * math.pi / headings)) % headings
        return (column, row, sector)

    return state_of


def fixed_foa_words(env, foas, seed: int, extractor: str | None = None):
    """State function: the words at ``foas``, read and with a codebook fitted as the default
    Saccade-Tree agent's are (``EPUCK_AGENT_DEFAULTS``: word kind unless ``extractor``,
    radius, codebook size)."""
    kind = {"extractor": extractor} if extractor else {}
    config = AgentConfig(**{**EPUCK_AGENT_DEFAULTS, **kind, "seed": seed})
    images = [env.reset(seed=seed + i)[0]["image"] for i in range(config.codebook_images)]
    codebook = make_codebook(config).fit(images)
    extractor = FoaExtractor(codebook, config.radius, config.extractor, cache_size=0)

    def state_of(observation, info):
        words = tuple(extractor.words(observation["image"], foas))
        state_of.read += len(words)
        state_of.empty += words.count(codebook.empty)
        return words

    state_of.read = state_of.empty = 0  # how often a FOA held no keypoint (EMPTY)
    return state_of


def learn_tabular(wrapped: TabularState, episodes: int, seed: int) -> TabularQAgent:
    """Tabular Q-learning on ``wrapped``'s states with the e-puck defaults' learning rate,
    discount and exploration (``EPUCK_AGENT_DEFAULTS``)."""
    agent = TabularQAgent(
        learning_rate=EPUCK_AGENT_DEFAULTS["learning_rate"],
        discount=EPUCK_AGENT_DEFAULTS["discount"],
        epsilon=EPUCK_AGENT_DEFAULTS["epsilon"],
        n_episodes=episodes,
        seed=seed,
        state_key="state",
    )
    return agent.learn(wrapped)


def pose_context(task: EpuckTask, cell: float, headings: int) -> dict:
    """What a saved pose table's states are: ``pose_cells(cell, headings)`` on ``task``."""
    return {"states": "pose", "cell": cell, "headings": headings, "task": dataclasses.asdict(task)}


def run(kind: str, task: EpuckTask, args, room: dict) -> dict:
    env = task.make_env(**room)
    if kind == "pose":
        state_of = pose_cells(args.cell, args.headings)
        context = pose_context(task, args.cell, args.headings)
    else:
        state_of = fixed_foa_words(env, args.foas, args.seed, args.extractor)
        context = {
            "states": "words",
            "foas": args.foas,
            "extractor": args.extractor or EPUCK_AGENT_DEFAULTS["extractor"],
            "codebook_seed": args.seed,
            "task": dataclasses.asdict(task),
        }
    wrapped = TabularState(env, state_of)
    started = time.perf_counter()
    agent = learn_tabular(wrapped, args.episodes, args.seed)
    seconds = time.perf_counter() - started
    if args.save:
        agent.save(args.save, context)
    learned = rates(GreedyOnState(agent, wrapped), wrapped, task.eval_starts, task.eval_seed)
    tenth = max(1, args.episodes // 10)
    return {
        "states": kind,
        "n_states": agent.summary()["n_states"],
        "episodes": args.episodes,
        "training_goal_rate_first_tenth": sum(r > 0 for r in agent.curve_[:tenth]) / tenth,
        "training_goal_rate_last_tenth": sum(r > 0 for r in agent.curve_[-tenth:]) / tenth,
        "training_seconds": seconds,
        **learned,
        **(
            {
                "extractor": args.extractor or EPUCK_AGENT_DEFAULTS["extractor"],
                "empty_word_fraction": state_of.empty / state_of.read,
            }
            if kind == "words"
            else {}
        ),
    }


def parse_foas(text: str) -> tuple[tuple[int, int], ...]:
    try:
        numbers = [int(part) for part in text.split(",")]
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"expected x,y,x,y,... pixels, got {text!r}") from error
    if not numbers or len(numbers) % 2:
        raise argparse.ArgumentTypeError(f"expected pairs x,y,x,y,..., got {text!r}")
    return tuple(zip(numbers[::2], numbers[1::2], strict=True))


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--method",
        "--states",
        dest="states",
        default="pose,words",
        help=f"comma-separated, of {STATES} (default: pose,words)",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=1000,
        help="learning episodes (default: 1000, "
        "as many as Saccade-Tree's default policy phases hold)",
    )
    parser.add_argument("--cell", type=float, default=CELL, help=f"pose cell side, m (default: {CELL})")
    parser.add_argument(
        "--headings",
        type=int,
        default=HEADINGS,
        help=f"heading sectors (default: {HEADINGS}, one per 30 deg turn)",
    )
    parser.add_argument(
        "--foas",
        type=parse_foas,
        default=parse_foas("80,120,160,120,240,120"),
        help="FOA centres x,y,... for the words state (default: three across the horizon)",
    )
    parser.add_argument(
        "--extractor",
        choices=EXTRACTORS,
        default=None,
        help=f"word kind of the words state (default: the defaults', "
        f"{EPUCK_AGENT_DEFAULTS['extractor']})",
    )
    parser.add_argument(
        "--walls",
        choices=WALL_STYLES,
        default=EpuckTask.walls,
        help=f"what the arena's walls show (default: {EpuckTask.walls})",
    )
    parser.add_argument(
        "--starts",
        type=int,
        default=EpuckTask.eval_starts,
        help=f"held-out start poses (default: {EpuckTask.eval_starts})",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="seeds learning and the codebook (default: 0)"
    )
    parser.add_argument("--summary", type=Path, default=None, help="write the results as JSON here")
    parser.add_argument(
        "--save",
        type=Path,
        default=None,
        help="write the learned table and what its states are as JSON here (one --states kind "
        "only); with --method ppo, a run folder for the model, its checkpoints and curve",
    )
    parser.add_argument(
        "--checkpoint-every",
        type=int,
        default=8192,
        help="--method ppo --save: steps between the checkpoints of the curve (default: 8192)",
    )
    parser.add_argument(
        "--validation-starts",
        type=int,
        default=EpuckTask.phase_eval_starts,
        help="--method ppo --save: the validation starts each checkpoint is evaluated from, "
        f"the tree's after every policy phase (default: {EpuckTask.phase_eval_starts})",
    )
    parser.add_argument(
        "--from", dest="from_model", type=Path, default=None, metavar="MODEL.zip",
        help="--method ppo: fine-tune this saved model (a run folder's model.zip) instead of a new one",
    )
    runkit.add_dataclass_arguments(parser, ppo_baseline.PpoSettings, title="ppo (--method ppo)")
    add_room_arguments(parser)
    parser.epilog = variations_table()
    args = parser.parse_args(argv)
    room = room_options(args)
    kinds = [kind.strip() for kind in args.states.split(",") if kind.strip()]
    unknown = sorted(set(kinds) - set(STATES))
    if unknown or not kinds:
        runkit.refuse(f"--states takes {STATES}, got {args.states!r}")
    if args.episodes < 1 or args.starts < 1 or args.cell <= 0 or args.headings < 1:
        runkit.refuse("--episodes, --starts and --headings must be >= 1 and --cell > 0")
    if args.save and len(kinds) > 1:
        runkit.refuse(f"--save writes one table: give one --states kind, not {args.states!r}")
    settings = runkit.dataclass_from_args(ppo_baseline.PpoSettings, args)
    if args.save and "ppo" not in kinds and args.save.is_dir():
        runkit.refuse(f"--save {args.save} is a folder; give a file name, e.g. {args.save / 'oracle.json'}")
    if "ppo" in kinds:
        if args.save and args.save.exists() and not args.save.is_dir():
            runkit.refuse(f"--save {args.save} is a file; --method ppo saves into a run folder")
        if args.checkpoint_every < 1 or args.validation_starts < 1:
            runkit.refuse("--checkpoint-every and --validation-starts must be >= 1, got "
                          f"{args.checkpoint_every} and {args.validation_starts}")
        if settings.problems():
            runkit.refuse("; ".join(settings.problems()))
        ppo_baseline.require_sb3()
    if args.from_model is not None:
        if kinds != ["ppo"]:
            runkit.refuse(f"--from fine-tunes a PPO model: give --method ppo alone, not {args.states!r}")
        if not args.from_model.is_file():
            runkit.refuse(f"--from {args.from_model}: no such file; give a PPO run folder's model.zip")
    if room:
        print(f"room: {describe_room(args.variant, room)}", flush=True)
    task = EpuckTask(eval_starts=args.starts, walls=args.walls, phase_eval_starts=args.validation_starts)
    results = []
    for kind in kinds:
        if kind == "ppo":
            results.append(ppo_baseline.run(task, settings, args.seed, folder=args.save,
                                            checkpoint_every=args.checkpoint_every, room=room,
                                            start_from=args.from_model))
            print(ppo_baseline.describe(results[-1]), flush=True)
            continue
        result = run(kind, task, args, room)
        results.append(result)
        print(
            f"{kind:>6}: greedy success {result['success_rate']:.0%}, collisions {result['collision_rate']:.0%} "
            f"from {args.starts} held-out starts; {result['n_states']} states; goal in "
            f"{result['training_goal_rate_first_tenth']:.0%} of the first and "
            f"{result['training_goal_rate_last_tenth']:.0%} of the last tenth of training; "
            f"{result['training_seconds']:.0f} s"
            + (
                f"; {result['empty_word_fraction']:.0%} of the FOAs EMPTY"
                if kind == "words"
                else ""
            ),
            flush=True,
        )
    if args.summary:
        runkit.write_summary_file(args.summary, results)
    return results


if __name__ == "__main__":
    main()
