"""Memory items gathered in tree-update phases and the aliasing detector.

Each step at leaf ``s_t`` stores (eq. 5 and 8)
``[tau_1..tau_q, e_{t,1}..e_{t,n}, a_t, Delta_t]``: the value read by each of
the leaf's candidate tests (words at its q candidate FOAs, then its history
tests), the action taken and the TD error. Table II calls a leaf aliased when,
for some action, the variance of ``Delta`` over its items exceeds
``aliasing_threshold``.

An item also keeps its transition (``r_{t+1}``, the next state, whether it ended the
episode), so that a memory kept across phases can have its TD errors recomputed with a
later Q (U-Tree's instances; docs/algorithm.md, 'Kept memory'), and the discounted return
that followed it in its episode, set when the episode ends (U-Tree's "future discounted
reward"; the ``utile-return`` split criterion, learner/refinement.py).
"""

from __future__ import annotations

import math

import numpy as np


class LeafMemory:
    """The items gathered under one leaf in one tree-update phase."""

    def __init__(self, candidates: tuple):
        self.candidates = tuple(candidates)
        self._values: list[list[int]] = []
        self._actions: list[int] = []
        self._deltas: list[float] = []
        self._steps: list[tuple[float, int, bool]] = []  # (reward, next state, terminated)
        self._returns: list[float] = []  # discounted return from the item on; NaN until set

    def add(self, values, action: int, delta: float, reward: float, next_state: int,
            terminated: bool) -> int:
        """One step's item: the candidates' values, ``a_t``, ``Delta_t`` and its transition;
        returns the item's index (for :meth:`set_return`)."""
        if len(values) != len(self.candidates):
            raise ValueError(f"expected {len(self.candidates)} candidate values, got {len(values)}")
        self._values.append([int(v) for v in values])
        self._actions.append(int(action))
        self._deltas.append(float(delta))
        self._steps.append((float(reward), int(next_state), bool(terminated)))
        self._returns.append(float("nan"))
        return len(self._actions) - 1

    def set_return(self, index: int, value: float) -> None:
        """The discounted return ``sum_k gamma^k r_{t+1+k}`` that followed item ``index`` to
        its episode's end."""
        self._returns[index] = float(value)

    def extend(self, other: LeafMemory) -> None:
        """Append ``other``'s items (gathered under the same candidates) after these."""
        if other.candidates != self.candidates:
            raise ValueError("memories of different candidate tests cannot be joined")
        self._values += other._values
        self._actions += other._actions
        self._deltas += other._deltas
        self._steps += other._steps
        self._returns += other._returns

    def keep_last(self, n_items: int) -> None:
        """Forget all but the newest ``n_items`` items."""
        if len(self) > n_items:
            for items in (self._values, self._actions, self._deltas, self._steps, self._returns):
                del items[: len(items) - n_items]

    def recompute_deltas(self, td_error) -> None:
        """Each item's ``Delta`` anew: ``td_error(action, reward, next_state, terminated)``
        (eq. 3 with today's Q, for items gathered under an older one)."""
        self._deltas = [
            float(td_error(action, *step)) for action, step in zip(self._actions, self._steps, strict=True)
        ]

    def to_dict(self) -> dict:
        """The items (not the candidates, which the tree's leaf holds)."""
        return {"values": self._values, "actions": self._actions, "deltas": self._deltas,
                "steps": [list(step) for step in self._steps],
                "returns": [None if math.isnan(r) else r for r in self._returns]}

    @classmethod
    def from_dict(cls, candidates: tuple, data: dict) -> LeafMemory:
        memory = cls(candidates)
        for values, action, delta, step in zip(
            data["values"], data["actions"], data["deltas"], data["steps"], strict=True
        ):
            memory.add(values, action, delta, *step)
        for index, value in enumerate(data.get("returns", [])):  # absent in older checkpoints
            if value is not None:
                memory.set_return(index, value)
        return memory

    def __len__(self) -> int:
        return len(self._actions)

    @property
    def values(self) -> np.ndarray:
        """Items x candidates matrix of the values read (eq. 4's ``Mem_k`` without a and Delta)."""
        return np.asarray(self._values, dtype=np.int64).reshape(len(self), len(self.candidates))

    @property
    def actions(self) -> np.ndarray:
        return np.asarray(self._actions, dtype=np.int64)

    @property
    def deltas(self) -> np.ndarray:
        return np.asarray(self._deltas, dtype=np.float64)

    @property
    def returns(self) -> np.ndarray:
        """Each item's discounted return to its episode's end (NaN where not set)."""
        return np.asarray(self._returns, dtype=np.float64)


def action_variances(actions: np.ndarray, deltas: np.ndarray, n_actions: int) -> np.ndarray:
    """``sigma^2(Delta)`` of the items of each action (population variance; 0 below two items)."""
    variances = np.zeros(n_actions)
    for action in range(n_actions):
        selected = deltas[actions == action]
        if selected.size > 1:
            variances[action] = selected.var()
    return variances


def is_aliased(memory: LeafMemory, n_actions: int, aliasing_threshold: float) -> bool:
    """Table II, ``checkAliasing``: some action's Delta variance exceeds the threshold."""
    if len(memory) == 0:
        return False
    variances = action_variances(memory.actions, memory.deltas, n_actions)
    return bool(np.any(variances > aliasing_threshold))


def largest_mean_delta(memory: LeafMemory, n_actions: int) -> float:
    """``max_a |mean Delta|`` over the actions tried at a leaf.

    With the tree and Q fixed, a mean TD error away from zero says Q itself is
    still off for that state and action, aliasing or not: no aliasing is not yet
    a learned policy (docs/algorithm.md, 'Learning').
    """
    actions, deltas = memory.actions, memory.deltas
    means = [abs(deltas[actions == a].mean()) for a in range(n_actions) if np.any(actions == a)]
    return float(max(means, default=0.0))
