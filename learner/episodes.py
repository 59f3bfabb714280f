"""What one episode and one phase of Table I measured, however they were run.

The agent's own loop (learner/agent.py) and the worker processes (learner/parallel.py)
both describe an episode as an :class:`EpisodeRecord`; a phase's :class:`PhaseStats`
are computed from its records in episode order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class EpisodeRecord:
    """One episode of a phase (its memory items and visit counts go elsewhere)."""

    episode: int
    kind: str
    steps: int
    episode_return: float
    success: bool
    abs_deltas: list
    visited: set
    duration_ns: int  # simulated time it took
    transitions: tuple | None = None  # fitted-q: (rows, actions, rewards, terminated) for Experience


@dataclass
class PhaseStats:
    """What one phase measured."""

    mean_return: float
    success_rate: float
    mean_abs_delta: float
    steps: int
    visited: frozenset


def phase_stats(episodes: list[EpisodeRecord], n_episodes: int) -> PhaseStats:
    """A phase's figures from its episodes, in episode order."""
    abs_deltas = [delta for record in episodes for delta in record.abs_deltas]
    return PhaseStats(
        mean_return=float(np.mean([record.episode_return for record in episodes])),
        success_rate=sum(record.success for record in episodes) / n_episodes,
        mean_abs_delta=float(np.mean(abs_deltas)) if abs_deltas else 0.0,
        steps=len(abs_deltas),
        visited=frozenset().union(*(record.visited for record in episodes)),
    )
