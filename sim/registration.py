"""Gymnasium ids of the project's grid and recognition environments (STYLE.md 2).

The lead's ``sim/__init__.py`` calls :func:`register_envs` on import, so
``gymnasium.make("SaccadeTree/VisualGridworld-v0")`` works after ``import sim``.
"""

from __future__ import annotations

import gymnasium

ENVIRONMENTS = (
    ("SaccadeTree/VisualGridworld-v0", "sim.gridworld:VisualGridworldEnv", 100),
    ("SaccadeTree/ObjectRecognition-v0", "sim.recognition:ObjectRecognitionEnv", 1),
)
"""``(id, entry_point, max_episode_steps)`` of every environment registered here."""


def register_envs() -> None:
    """Register :data:`ENVIRONMENTS` with Gymnasium, skipping ids already registered."""
    for env_id, entry_point, max_episode_steps in ENVIRONMENTS:
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id, entry_point=entry_point, max_episode_steps=max_episode_steps
            )
