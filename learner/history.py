"""The agent's recent actions, states and percepts (paper section III.B, eq. 7).

``e_{t,j} = (a_{t-j}, s_{t-j})`` for ``j = 1..n``, with ``NULL`` before the
episode start. States are leaf ids of the tree as it was when they were
reached; history tests read them through the tree's ancestry (see
:class:`learner.tree.HistoryTest`), so they keep their meaning as the tree grows.
Beside each pair the history keeps the percept of that decision, so that a test
may read a FOA of what was seen ``j`` steps ago (:class:`learner.tree.PastSaccadeTest`,
U-Tree's memory of past observations; docs/algorithm.md, 'Memory of what was seen').
"""

from __future__ import annotations

from collections import deque

#: The value of a history entry before the episode start (eq. 7's ``Null``).
NULL = -1


class History:
    """The last ``depth`` (action, state, percept) entries of the current episode."""

    def __init__(self, depth: int):
        if int(depth) != depth or depth < 0:
            raise ValueError(f"history depth must be a whole number >= 0, got {depth!r}")
        self.depth = int(depth)
        self._entries: deque[tuple] = deque(maxlen=max(self.depth, 1))

    def reset(self) -> None:
        """Forget everything: a new episode starts."""
        self._entries.clear()

    def push(self, action: int, state: int, percept=None) -> None:
        """Record that ``action`` was taken in ``state`` (the leaf reached) on ``percept``."""
        self._entries.appendleft((int(action), int(state), percept))

    def action(self, lag: int) -> int:
        """``a_{t-lag}``, or NULL."""
        return self._entries[lag - 1][0] if lag <= len(self._entries) else NULL

    def state(self, lag: int) -> int:
        """``s_{t-lag}`` (a leaf id), or NULL."""
        return self._entries[lag - 1][1] if lag <= len(self._entries) else NULL

    def percept(self, lag: int):
        """The :class:`learner.percept.Percept` of the decision ``lag`` steps ago, or None."""
        return self._entries[lag - 1][2] if lag <= len(self._entries) else None
