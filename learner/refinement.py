"""Tree refinement by the variance reduction of eq. 6 (Table III).

For an aliased leaf, every candidate test ``p`` and action ``a`` is scored by

    gain(p, a) = sigma^2(L_a) - sum_c |L_{a,p,c}| / |L_a| * sigma^2(L_{a,p,c})

where ``L_a`` are the TD errors of the leaf's items with action ``a`` and
``L_{a,p,c}`` those among them whose candidate ``p`` read the value ``c``. The
paper's second line of eq. 6 ("argmax of the weighted sum") is a typo: the
split maximises the reduction (docs/algorithm.md, 'Learning'). The leaf is split on ``p*`` only
when the best gain exceeds ``min_gain``. With binary splits (not in the paper;
docs/algorithm.md, 'Binary splits') the groups ``c`` of a candidate are one value and all
the others, so ``p`` ranges over (candidate, value) pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import f as f_distribution

from learner.memory import LeafMemory
from learner.tree import is_state_test


def variance_reduction(deltas: np.ndarray, values: np.ndarray) -> float:
    """eq. 6 for one action and one candidate: ``sigma^2(L_a) - sum_c w_c sigma^2(L_{a,p,c})``."""
    return _reduction(deltas, values)[0]


def _reduction(deltas, values) -> tuple[float, float, int, int]:
    """eq. 6's reduction, the weighted within-group variance, the groups ``k`` and items ``N``."""
    deltas = np.asarray(deltas, dtype=np.float64)
    values = np.asarray(values)
    if deltas.size < 2:
        return 0.0, 0.0, 1, int(deltas.size)
    within = 0.0
    groups = np.unique(values)
    for value in groups:
        group = deltas[values == value]
        within += group.size / deltas.size * group.var()
    return float(deltas.var() - within), within, int(groups.size), int(deltas.size)


def split_statistics(deltas: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """eq. 6's reduction and the p-value of its F-test (1 where the test is undefined)."""
    gain, within, k, n = _reduction(deltas, values)
    if k < 2 or n <= k:
        return gain, 1.0
    if within <= 0.0:
        return gain, 0.0 if gain > 0.0 else 1.0
    statistic = (gain / (k - 1)) / (within * n / (n - k) / n)
    return gain, float(f_distribution.sf(statistic, k - 1, n - k))


@dataclass(frozen=True)
class Split:
    """The winning candidate of eq. 6 for one leaf."""

    candidate: int  # index into the leaf's candidates
    action: int  # a*
    gain: float
    value_counts: dict  # value read at p* -> number of items (all actions), the new children
    value: int | None = None  # binary splits: the value singled out (children 1: it, 0: the rest)


def pooled_values(values: np.ndarray, min_items: int) -> np.ndarray:
    """One candidate's column of values with each value read fewer than ``min_items`` times
    replaced by the commonest value (ties: the lowest), the child that would take its items."""
    observed, counts = np.unique(values, return_counts=True)
    rare = observed[counts < min_items]
    if rare.size == 0:
        return values
    commonest = observed[np.argmax(counts)]
    return np.where(np.isin(values, rare), commonest, values)


def partitions(column: np.ndarray, binary: bool):
    """The ways one candidate may split the items, as ``(value, column)``: a child per value
    read (``value`` None), or with ``binary`` and three values or more, each value read
    against all the others (the column 1 where it was read, else 0)."""
    observed = np.unique(column)
    if not binary or observed.size < 3:
        return [(None, column)]
    return [(int(value), (column == value).astype(np.int64)) for value in observed]


def best_split(
    memory: LeafMemory,
    n_actions: int,
    min_gain: float = 1e-9,
    min_child_items: int = 1,
    max_p_value: float = 1.0,
    by_significance: bool = False,
    binary: bool = False,
) -> Split | None:
    """``[p*, a*]`` of eq. 6 over all candidates and actions, or None when no gain exceeds ``min_gain``.

    With ``by_significance`` the pair with the smallest p-value wins (ties: the larger
    reduction), as U-Tree picks its most significant split, instead of the largest
    reduction: a consistent difference over many items beats a large one over few.
    With ``binary`` a candidate that reads three values or more (a state-history test
    excepted, its values are subtrees) splits the items into one value and the rest
    (:func:`partitions`), scored by the same eq. 6 on the two groups.

    Ties go to the first candidate (a binary one's lowest value first), then the lowest
    action, so the choice is deterministic. Candidates that read one value on every item cannot split,
    nor can those with fewer than two values read on ``min_child_items`` items or more.
    """
    if len(memory) == 0 or not memory.candidates:
        return None
    actions, deltas = memory.actions, memory.deltas
    values = np.column_stack(
        [pooled_values(column, min_child_items) for column in memory.values.T]
    ).reshape(len(memory), len(memory.candidates))
    columns = [
        (candidate, value, column)
        for candidate, test in enumerate(memory.candidates)
        for value, column in partitions(values[:, candidate], binary and not is_state_test(test))
    ]
    best: tuple[tuple, int, int | None, int] | None = None
    tests = max_p_value < 1.0 or by_significance
    for action in range(n_actions):
        chosen = actions == action
        if chosen.sum() < 2:
            continue
        for candidate, value, column in columns:
            if tests:
                gain, p_value = split_statistics(deltas[chosen], column[chosen])
            else:
                gain, p_value = variance_reduction(deltas[chosen], column[chosen]), 0.0
            score = (-p_value, gain) if by_significance else (gain,)
            if gain > min_gain and p_value < max_p_value and (best is None or score > best[0]):
                best = (score, candidate, value, action)
    if best is None:
        return None
    score, candidate, value, action = best
    column = values[:, candidate] if value is None else (values[:, candidate] == value).astype(int)
    observed, counts = np.unique(column, return_counts=True)
    return Split(
        candidate,
        action,
        score[-1],
        {int(v): int(n) for v, n in zip(observed, counts, strict=True)},
        value,
    )
