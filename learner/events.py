"""What the learner tells its observers while it runs.

The learner knows nothing of logging, plotting or progress bars: it calls the
methods of a :class:`Callback` at each decision, at each episode end, after
each refinement and after each phase. Recorders (the ``recording`` package),
progress bars and tests subscribe by subclassing :class:`Callback` and
overriding what they need. Every field is a plain Python or numpy value.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Phase kinds of Table I.
TREE_UPDATE = "tree-update"  # RL fixed, memories gathered (lines 3-9)
POLICY = "policy"  # tree fixed, Q-learning (lines 15-20)
EVALUATION = "evaluation"  # greedy rollouts, nothing learned


@dataclass(frozen=True)
class StepEvent:
    """One decision: the image seen, where the agent looked, what it did.

    ``time_ns`` is simulated time in integer nanoseconds, increasing over the
    whole run (one tick per decision unless the environment reports its own
    clock in ``info["time"]``, in seconds).
    """

    time_ns: int
    phase: int  # index of the phase (0-based, counting every phase run)
    phase_kind: str  # TREE_UPDATE, POLICY or EVALUATION
    episode: int  # episode index within the whole run
    step: int  # step index within the episode (0-based)
    image: np.ndarray  # the image the decision was made on (H x W x 3 uint8, or H x W)
    scanpath: tuple[tuple[int, int], ...]  # FOA centres (x, y) visited, in order
    words: tuple[int, ...]  # codeword read at each FOA (n_codewords means EMPTY)
    radius: int  # FOA radius in pixels
    state: int  # node id of the leaf reached
    action: int
    action_name: str
    reward: float
    td_error: float  # eq. 3's Delta_t; NaN where not computed
    terminated: bool
    truncated: bool
    info: dict[str, Any] = field(default_factory=dict)  # the environment's info after the step


@dataclass(frozen=True)
class EpisodeEvent:
    """The end of an episode."""

    time_ns: int
    phase: int
    phase_kind: str
    episode: int
    steps: int
    episode_return: float
    success: bool  # the episode ended with a positive terminal reward


@dataclass(frozen=True)
class PhaseEvent:
    """The end of a phase, with its measures (docs/algorithm.md, 'Measures')."""

    time_ns: int
    phase: int
    phase_kind: str
    n_states: int
    avg_depth: float
    mean_return: float
    success_rate: float
    n_aliased: int  # aliased leaves found (tree-update phases; 0 otherwise)
    n_splits: int  # leaves split after this phase
    greedy_success: float | None = None  # learn(evaluate=...)'s figure after a policy phase
    memory_items: int | None = None  # memory items a tree-update phase's refinement judged


class Callback:
    """Base class for observers of a run; every method does nothing by default."""

    def on_step(self, event: StepEvent) -> None:
        """Called after each decision and environment step."""

    def on_episode_end(self, event: EpisodeEvent) -> None:
        """Called when an episode terminates or is truncated."""

    def on_tree_change(self, time_ns: int, tree: dict) -> None:
        """Called with the tree's JSON form (``SaccadeTree.to_dict()``) after each refinement or pruning."""

    def on_phase_end(self, event: PhaseEvent) -> None:
        """Called after each phase."""

    def wants_full_episode(self, episode: int) -> bool:
        """Whether step events (with images) are wanted for this episode; lets recorders skip work."""
        return True


class CallbackList(Callback):
    """Fans every call out to several callbacks."""

    def __init__(self, callbacks=()):
        self.callbacks = [c for c in callbacks if c is not None]

    def on_step(self, event):
        for callback in self.callbacks:
            if callback.wants_full_episode(event.episode):
                callback.on_step(event)

    def on_episode_end(self, event):
        for callback in self.callbacks:
            callback.on_episode_end(event)

    def on_tree_change(self, time_ns, tree):
        for callback in self.callbacks:
            callback.on_tree_change(time_ns, tree)

    def on_phase_end(self, event):
        for callback in self.callbacks:
            callback.on_phase_end(event)

    def wants_full_episode(self, episode):
        return any(c.wants_full_episode(episode) for c in self.callbacks)
