"""The Q-table whose rows are the tree's leaves, and action selection.

Q-learning (eq. 2) with the TD error of eq. 3:
``Delta_t = r_{t+1} + gamma * max_a Q(s_{t+1}, a) - Q(s_t, a_t)``, with no
bootstrap from a terminal step. Actions are chosen epsilon-greedily or by a
softmax (Boltzmann) over the row (section II.B).
"""

from __future__ import annotations

import numpy as np

SELECTIONS = ("epsilon-greedy", "softmax")


class QTable:
    """``Q(s, a)`` for leaf ids ``s`` and actions ``0..n_actions-1``."""

    def __init__(self, n_actions: int, initial_value: float = 0.0):
        if int(n_actions) != n_actions or n_actions < 1:
            raise ValueError(f"n_actions must be a whole number >= 1, got {n_actions!r}")
        self.n_actions = int(n_actions)
        self.initial_value = float(initial_value)
        self.rows: dict[int, np.ndarray] = {}

    def row(self, state: int) -> np.ndarray:
        """The row of ``state`` (created at the initial value when first met)."""
        row = self.rows.get(state)
        if row is None:
            row = self.rows[state] = np.full(self.n_actions, self.initial_value)
        return row

    def value(self, state) -> float:
        """``max_a Q(state, a)``."""
        return float(np.max(self.row(state)))

    def td_error(self, state, action, reward, next_state, terminal, gamma, value=None) -> float:
        """eq. 3's ``Delta_t``; a terminal step does not bootstrap. ``value(next_state)`` is
        what the next state is worth: :meth:`value` unless given (a kept memory's next state
        may have been split since: ``SaccadeTree.expected``)."""
        worth = self.value if value is None else value
        target = reward if terminal else reward + gamma * worth(next_state)
        return float(target - self.row(state)[action])

    def update(self, state, action, reward, next_state, terminal, alpha, gamma) -> float:
        """Q-learning (eq. 2): ``Q(s,a) += alpha * Delta_t``; returns ``Delta_t``."""
        delta = self.td_error(state, action, reward, next_state, terminal, gamma)
        self.row(state)[action] += alpha * delta
        return delta

    def greedy(self, state: int) -> int:
        """The best action of ``state`` (the lowest index among ties)."""
        return int(np.argmax(self.row(state)))

    def select(self, state, rng, selection="epsilon-greedy", epsilon=0.1, temperature=0.1) -> int:
        """Draw an action for learning; ties of the greedy choice are broken at random."""
        row = self.row(state)
        if selection == "epsilon-greedy":
            if rng.random() < epsilon:
                return int(rng.integers(self.n_actions))
            best = np.flatnonzero(row == row.max())
            return int(best[0] if best.size == 1 else rng.choice(best))
        if selection == "softmax":
            logits = (row - row.max()) / temperature
            weights = np.exp(logits)
            return int(rng.choice(self.n_actions, p=weights / weights.sum()))
        raise ValueError(f"selection must be one of {SELECTIONS}, got {selection!r}")

    def inherit(self, parent: int, children) -> None:
        """New leaves start from their parent's row (docs/algorithm.md, 'Learning')."""
        source = self.row(parent).copy()
        for child in children:
            self.rows[child] = source.copy()
        self.rows.pop(parent, None)

    def to_dict(self) -> dict:
        return {
            "n_actions": self.n_actions,
            "initial_value": self.initial_value,
            "rows": [[state, row.tolist()] for state, row in sorted(self.rows.items())],
        }

    @classmethod
    def from_dict(cls, data: dict, state=int) -> QTable:
        """The table :meth:`to_dict` wrote; ``state`` turns a JSON state back into a row key
        (leaf ids: ``int``; the tabular baseline's positions: tuples, ``learner.tabular``)."""
        table = cls(data["n_actions"], data["initial_value"])
        for key, row in data["rows"]:
            row = np.asarray(row, dtype=np.float64)
            if row.shape != (table.n_actions,):
                raise ValueError(
                    f"Q row of state {key} has shape {row.shape}, expected ({table.n_actions},)"
                )
            table.rows[state(key)] = row
        return table
