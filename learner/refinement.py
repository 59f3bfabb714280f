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

The utile criterion (``criterion="utile"``; not in the paper; docs/algorithm.md, 'Utile
splits') asks instead what McCallum's U-Tree asks of a distinction: whether the children
would act differently. Each item's TD target ``y = r + gamma max_b Q(s', b)`` is
``Q(s, a) + Delta`` (eq. 3); ``a_0`` is the action of the largest mean target over the
leaf's items, ``a_c`` that over child ``c``'s, and

    gain(p) = sum_c |L_{p,c}| / |L| * (mean y_{c,a_c} - mean y_{c,a_0})

counting only the children where ``a_c`` beats ``a_0`` by a one-sided Welch t-test at
the split's significance level: the value a greedy policy gains by telling the children
apart. A split that explains one action's TD errors but leaves every child's best action
as it was (eq. 6 can prefer such a split) gains nothing here. With
``criterion="utile-return"`` ``y`` is instead the discounted return that followed the item
to its episode's end (U-Tree's future discounted reward), which does not bootstrap from the
values of the (aliased) next states.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import f_oneway, ttest_ind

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
    groups = (deltas[values == value] for value in np.unique(values))
    return gain, float(f_oneway(*groups).pvalue)


SPLIT_CRITERIA = ("variance", "utile", "utile-return")


def utile_statistics(
    targets: np.ndarray, actions: np.ndarray, column: np.ndarray, n_actions: int,
    max_p_value: float = 1.0, min_items: int = 2,
) -> tuple[float, float, int]:
    """The utile gain of one candidate's ``column`` (module docstring), the p-value of its
    most significant child and that child's best action ``a_c`` (``-1`` where no child
    gains). A mean needs ``min_items`` items of its action in its group."""

    def best(selected):
        means = np.full(n_actions, -np.inf)
        for action in range(n_actions):
            group = targets[selected & (actions == action)]
            if group.size >= min_items:
                means[action] = group.mean()
        return means

    overall = best(np.ones(targets.size, bool))
    if not np.isfinite(overall).any():
        return 0.0, 1.0, -1
    default = int(np.argmax(overall))
    gain, p_min, acting, weight = 0.0, 1.0, -1, 0.0
    for value in np.unique(column):
        child = column == value
        means = best(child)
        own = int(np.argmax(means))
        if own == default or not means[own] > means[default] > -np.inf:
            continue
        p_value = welch_p_value(targets[child & (actions == own)], targets[child & (actions == default)])
        p_min = min(p_min, p_value)
        if p_value < max_p_value:
            share = child.sum() / column.size
            gain += share * (means[own] - means[default])
            if share > weight:
                acting, weight = own, share
    return float(gain), p_min, acting


def welch_p_value(ours: np.ndarray, theirs: np.ndarray) -> float:
    """One-sided Welch t-test that ``ours`` has the larger mean (two items or more each);
    0 where both samples are constant and ours is larger, 1 where they are equal."""
    se_ours, se_theirs = ours.var(ddof=1) / ours.size, theirs.var(ddof=1) / theirs.size
    difference = ours.mean() - theirs.mean()
    if se_ours + se_theirs <= 1e-12 * max(difference**2, 1e-300):  # scipy gives nan there
        return 0.0 if difference > 0 else 1.0
    return float(ttest_ind(ours, theirs, equal_var=False, alternative="greater").pvalue)


@dataclass(frozen=True)
class Split:
    """The winning candidate of eq. 6 (or of the utile criterion) for one leaf."""

    candidate: int  # index into the leaf's candidates
    action: int  # a* of eq. 6; utile: the best action of the largest child that gains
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
    criterion: str = "variance",
    q_values: np.ndarray | None = None,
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

    With ``criterion="utile"`` a candidate is scored once, not per action, by
    :func:`utile_statistics` on the items' TD targets, ``q_values[a] + Delta`` (``q_values``:
    the leaf's row of Q, required), with ``"utile-return"`` on their returns;
    ``max_p_value`` is then the level of its t-tests.
    """
    if criterion not in SPLIT_CRITERIA:
        raise ValueError(f"criterion must be one of {SPLIT_CRITERIA}, got {criterion!r}")
    if len(memory) == 0 or not memory.candidates:
        return None
    values = np.column_stack(
        [pooled_values(column, min_child_items) for column in memory.values.T]
    ).reshape(len(memory), len(memory.candidates))
    columns = [
        (candidate, value, column)
        for candidate, test in enumerate(memory.candidates)
        for value, column in partitions(values[:, candidate], binary and not is_state_test(test))
    ]
    best: tuple[tuple, int, int | None, int] | None = None
    for candidate, value, gain, p_value, action in _scored(
        memory, columns, n_actions, max_p_value, by_significance, criterion, q_values
    ):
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


def _scored(memory, columns, n_actions, max_p_value, by_significance, criterion, q_values):
    """``(candidate, value, gain, p_value, action)`` for every way to split, in the
    order ties are broken: per action then candidate for eq. 6, per candidate for utile."""
    actions, deltas = memory.actions, memory.deltas
    if criterion != "variance":
        if criterion == "utile-return":
            targets = memory.returns
        elif q_values is None:
            raise ValueError("the utile criterion needs the leaf's Q values (q_values)")
        else:
            targets = np.asarray(q_values, dtype=np.float64)[actions] + deltas
        known = np.isfinite(targets)  # items of an older checkpoint may lack their return
        for candidate, value, column in columns:
            gain, p_value, action = utile_statistics(
                targets[known], actions[known], column[known], n_actions, max_p_value
            )
            yield candidate, value, gain, p_value, action
        return
    tests = max_p_value < 1.0 or by_significance  # else eq. 6 alone, as the paper
    for action in range(n_actions):
        chosen = actions == action
        if chosen.sum() < 2:
            continue
        for candidate, value, column in columns:
            if tests:
                gain, p_value = split_statistics(deltas[chosen], column[chosen])
            else:
                gain, p_value = variance_reduction(deltas[chosen], column[chosen]), 0.0
            yield candidate, value, gain, p_value, action
