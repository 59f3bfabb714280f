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
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import gymnasium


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

ENVIRONMENTS = (
    Registration(GRIDWORLD_ID, "sim.gridworld:VisualGridworldEnv", 100, {}),
    Registration(RECOGNITION_ID, "sim.recognition:ObjectRecognitionEnv", 1, {}),
    Registration(
        EPUCK_ID,
        "sim.epuck:EpuckServoEnv",
        40,
        {"turn_angle": math.radians(30.0), "forward_distance": 0.08, "step_reward": -0.01},
    ),
)
"""Every environment of the project: id, entry point, ``max_episode_steps``, keyword arguments."""


def register_envs() -> None:
    """Register :data:`ENVIRONMENTS` with Gymnasium, skipping ids already registered."""
    for env_id, entry_point, max_episode_steps, kwargs in ENVIRONMENTS:
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point=entry_point,
                max_episode_steps=max_episode_steps,
                kwargs=dict(kwargs),
            )
