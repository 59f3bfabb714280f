"""Memory items gathered in tree-update phases and the aliasing detector.

Each step at leaf ``s_t`` stores (eq. 5 and 8)
``[tau_1..tau_q, e_{t,1}..e_{t,n}, a_t, Delta_t]``: the value read by each of
the leaf's candidate tests (words at its q candidate FOAs, then its history
tests), the action taken and the TD error. Table II calls a leaf aliased when,
for some action, the variance of ``Delta`` over its items exceeds
``aliasing_threshold``.
"""

from __future__ import annotations

import numpy as np


class LeafMemory:
    """The items gathered under one leaf in one tree-update phase."""

    def __init__(self, candidates: tuple):
        self.candidates = tuple(candidates)
        self._values: list[list[int]] = []
        self._actions: list[int] = []
        self._deltas: list[float] = []

    def add(self, values, action: int, delta: float) -> None:
        if len(values) != len(self.candidates):
            raise ValueError(f"expected {len(self.candidates)} candidate values, got {len(values)}")
        self._values.append([int(v) for v in values])
        self._actions.append(int(action))
        self._deltas.append(float(delta))

    def extend(self, other: LeafMemory) -> None:
        """Append ``other``'s items (gathered under the same candidates) after these."""
        if other.candidates != self.candidates:
            raise ValueError("memories of different candidate tests cannot be joined")
        self._values += other._values
        self._actions += other._actions
        self._deltas += other._deltas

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
