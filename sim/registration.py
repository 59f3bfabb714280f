"""The Gymnasium ids of the project's environments: one table, registered on ``import sim``.

After ``import sim``, ``gymnasium.make(env_id)`` builds any environment of
:data:`ENVIRONMENTS` with its step limit (a ``TimeLimit``) and its keyword
arguments; keyword arguments given to ``gymnasium.make`` override them.

The e-puck is registered with the settings of the task the project trains and
evaluates (``experiments.epuck.EpuckTask``, docs/epuck.md "Training"): 40 decisions
per episode, 30 degree turns, 0.08 m forward steps and a cost of time of -0.01 a
step. The class :class:`sim.epuck.EpuckServoEnv` keeps its own defaults (0.05 m
forward steps, no cost of time): the macro-steps its docstring and docs/epuck.md
measure.

:data:`VARIATIONS` names changed rooms of the e-puck task (docs/variations.md): each is
registered as ``SaccadeTree/EpuckServo-<name>-v0``, the registered task in a room that
differs from the training room, grouped as Procgen and the DeepMind Control
generalisation benchmark group theirs. None of the project's own training uses them;
``eval_epuck.py --variant NAME`` evaluates a trained model in one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import gymnasium

from sim.arena import TEXTURE_DIR, VARIATION_TEXTURE_SUBDIR


class Registration(NamedTuple):
    """One row of :data:`ENVIRONMENTS`."""

    env_id: str
    entry_point: str
    max_episode_steps: int
    kwargs: Mapping[str, Any]
    """Keyword arguments of the env class, over its own defaults."""


GRIDWORLD_ID = "SaccadeTree/VisualGridworld-v0"
RECOGNITION_ID = "SaccadeTree/ObjectRecognition-v0"
EPUCK_ID = "SaccadeTree/EpuckServo-v0"
EPUCK_TASK_KWARGS = {
    "turn_angle": math.radians(30.0),
    "forward_distance": 0.08,
    "step_reward": -0.01,
}
"""The project's task over ``EpuckServoEnv``'s own defaults (``experiments.epuck.EpuckTask``)."""
EPUCK_MAX_EPISODE_STEPS = 40

ENVIRONMENTS = (
    Registration(GRIDWORLD_ID, "sim.gridworld:VisualGridworldEnv", 100, {}),
    Registration(RECOGNITION_ID, "sim.recognition:ObjectRecognitionEnv", 1, {}),
    Registration(EPUCK_ID, "sim.epuck:EpuckServoEnv", EPUCK_MAX_EPISODE_STEPS, EPUCK_TASK_KWARGS),
)
"""Every environment of the project: id, entry point, ``max_episode_steps``, keyword arguments."""

VARIATION_GROUPS = ("appearance-easy", "appearance-hard", "distractor", "layout")
"""How far a variation is from the training room, as Procgen and the DeepMind Control
generalisation benchmark group theirs: the light changed (easy), images never seen on a wall
or the floor (hard), an object that only shows (distractor), the goal or the obstacle moved
(layout)."""


@dataclass(frozen=True)
class Variation:
    """One named room of :data:`VARIATIONS`: the e-puck task in a room changed by ``options``."""

    name: str
    group: str
    """One of :data:`VARIATION_GROUPS`."""
    description: str
    """One line: what differs from the training room."""
    options: Mapping[str, Any]
    """``EpuckServoEnv`` keyword arguments of the change (``sim.arena.ArenaVariation``'s fields)."""

    @property
    def env_id(self) -> str:
        return f"SaccadeTree/EpuckServo-{self.name}-v0"


def _variation_image(name: str) -> str:
    """A shipped image no training room shows (experiments/make_textures.py made it)."""
    return str(TEXTURE_DIR / VARIATION_TEXTURE_SUBDIR / name)


VARIATIONS = (
    Variation(
        "Dim", "appearance-easy", "the light at 0.7 of its brightness", {"light_brightness": 0.7}
    ),
    Variation(
        "Warm",
        "appearance-easy",
        "a warm light tint, RGB (1, 0.85, 0.65)",
        {"light_colour": (1.0, 0.85, 0.65)},
    ),
    Variation(
        "NoiseWall",
        "appearance-hard",
        "the north wall shows blurred coloured noise instead of the cat",
        {"wall_images": {"north": _variation_image("noise_wall.png")}},
    ),
    Variation(
        "NoiseFloor",
        "appearance-hard",
        "the floor shows fine blurred coloured noise instead of gravel",
        {"floor_image": _variation_image("noise_floor.png")},
    ),
    Variation(
        "RedBox",
        "distractor",
        "a red 0.06 m box by the west wall, seen by the camera only",
        {
            "distractor": {
                "rgb": (0.9, 0.1, 0.1),
                "size": (0.06, 0.06, 0.06),
                "position": (-0.3, 0.0),
            }
        },
    ),
    Variation(
        "GoalNorthWest",
        "layout",
        "the goal and its posters in the north-west corner",
        {"goal_corner": "north-west"},
    ),
    Variation(
        "ObstacleOffCentre",
        "layout",
        "the obstacle moved off centre to (0.1, -0.1)",
        {"obstacle_position": (0.1, -0.1)},
    ),
)
"""The named variations, in :data:`VARIATION_GROUPS` order: registered as ``env_id`` with the
project's task (``EPUCK_TASK_KWARGS``, ``EPUCK_MAX_EPISODE_STEPS``) and ``options``."""


def variation(name: str) -> Variation:
    """The row of :data:`VARIATIONS` called ``name``, or a one-line ValueError listing them."""
    for row in VARIATIONS:
        if row.name == name:
            return row
    raise ValueError(
        f"no variation {name!r}; the named variations are {', '.join(row.name for row in VARIATIONS)}"
    )


def register_envs() -> None:
    """Register :data:`ENVIRONMENTS` and :data:`VARIATIONS` with Gymnasium, skipping ids
    already registered."""
    rooms = [
        Registration(
            row.env_id,
            "sim.epuck:EpuckServoEnv",
            EPUCK_MAX_EPISODE_STEPS,
            {**EPUCK_TASK_KWARGS, **row.options},
        )
        for row in VARIATIONS
    ]
    for env_id, entry_point, max_episode_steps, kwargs in (*ENVIRONMENTS, *rooms):
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point=entry_point,
                max_episode_steps=max_episode_steps,
                kwargs=dict(kwargs),
            )
