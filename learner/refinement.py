"""Tree refinement by the variance reduction of eq. 6 (Table III).

For an aliased leaf, every candidate test ``p`` and action ``a`` is scored by

    gain(p, a) = sigma^2(L_a) - sum_c |L_{a,p,c}| / |L_a| * sigma^2(L_{a,p,c})

where ``L_a`` are the TD errors of the leaf's items with action ``a`` and
``L_{a,p,c}`` those among them whose candidate ``p`` read the value ``c``. The
paper's second line of eq. 6 ("argmax of the weighted sum") is a typo: the
split maximises the reduction (SPEC.md 3). The leaf is split on ``p*`` only
when the best gain exceeds ``min_gain``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from learner.memory import LeafMemory


def variance_reduction(deltas: np.ndarray, values: np.ndarray) -> float:
    """eq. 6 for one action and one candidate: ``sigma^2(L_a) - sum_c w_c sigma^2(L_{a,p,c})``."""
    deltas = np.asarray(deltas, dtype=np.float64)
    values = np.asarray(values)
    if deltas.size < 2:
        return 0.0
    within = 0.0
    for value in np.unique(values):
        group = deltas[values == value]
        within += group.size / deltas.size * group.var()
    return float(deltas.var() - within)


@dataclass(frozen=True)
class Split:
    """The winning candidate of eq. 6 for one leaf."""

    candidate: int  # index into the leaf's candidates
    action: int  # a*
    gain: float
    value_counts: dict  # value read at p* -> number of items (all actions), the new children


def best_split(memory: LeafMemory, n_actions: int, min_gain: float = 1e-9) -> Split | None:
    """``[p*, a*]`` of eq. 6 over all candidates and actions, or None when no gain exceeds ``min_gain``.

    Ties go to the first candidate, then the lowest action, so the choice is
    deterministic. Candidates that read one value on every item cannot split.
    """
    if len(memory) == 0 or not memory.candidates:
        return None
    values, actions, deltas = memory.values, memory.actions, memory.deltas
    best: tuple[float, int, int] | None = None
    for action in range(n_actions):
        chosen = actions == action
        if chosen.sum() < 2:
            continue
        for candidate in range(len(memory.candidates)):
            gain = variance_reduction(deltas[chosen], values[chosen, candidate])
            if gain > min_gain and (best is None or gain > best[0]):
                best = (gain, candidate, action)
    if best is None:
        return None
    gain, candidate, action = best
    observed, counts = np.unique(values[:, candidate], return_counts=True)
    return Split(
        candidate, action, gain, {int(v): int(n) for v, n in zip(observed, counts, strict=True)}
    )
