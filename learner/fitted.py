"""Fitted trees: the whole Saccade-Tree regrown by fitted Q iteration on the kept experience.

Not in the paper (docs/algorithm.md, 'Fitted trees'; ``AgentConfig.tree_fitting =
"fitted-q"``). Table I grows the tree one split at a time, each split judged on one
phase's TD errors (eq. 3, 6) against values learned online on the partition as it was;
a split, once made, stays. Here every decision of the learning run is kept (bounded, the
newest ``fitted_experience``) with what a fixed set of tests read in it: the words at a
grid of FOAs (:class:`learner.tree.SaccadeTest`), the same FOAs of the previous percepts
(:class:`learner.tree.PastSaccadeTest`) and the previous actions
(:class:`learner.tree.HistoryTest`). After each tree-update phase the tree and Q are
regrown from all of it by fitted Q iteration (Ernst, Geurts and Wehenkel 2005, with the
Saccade-Tree's multiway splits):

1. targets ``y_t = r_{t+1} + gamma max_a Q(s_{t+1}, a)`` (eq. 3's target, ``r_{t+1}``
   alone at a terminal step), with the previous round's tree and Q (0 at first); with
   ``fitted_lambda`` above 0 the lambda-return instead (Peng and Williams' Q(lambda)),
   ``y_t = r_{t+1} + gamma ((1 - lambda) max_a Q(s_{t+1}, a) + lambda y_{t+1})`` within an
   episode, which leans less on the values of aliased next states;
2. a tree grown best first, to ``fitted_leaves`` leaves: a leaf is split on the test whose
   children explain most of the squared error of the targets, each action's items about
   their own mean (eq. 6's variance reduction, summed over the actions); a value with
   fewer than ``fitted_min_items`` items joins the commonest value's child, as an unseen
   value does at traversal (:meth:`learner.tree.SaccadeTree.child_key`);
3. ``Q(s, a)`` = the mean target of the leaf's items of action ``a`` (the parent's where
   the leaf has none), and back to 1, ``fitted_iterations`` times.

A decision still reads only the FOAs on its path through the tree: the grid is what
learning reads, not what acting reads.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from learner.foa import valid_centre_ranges
from learner.history import NULL
from learner.qtable import QTable
from learner.tree import HistoryTest, PastSaccadeTest, SaccadeTest, SaccadeTree


def grid_points(width: int, height: int, radius: int, columns: int, rows: int) -> list:
    """``columns x rows`` FOA centres spread evenly over the centres a FOA fits at, row by row."""
    xs, ys = valid_centre_ranges(width, height, radius)
    return [
        (int(x), int(y))
        for y in np.linspace(ys.start, ys.stop - 1, rows).round()
        for x in np.linspace(xs.start, xs.stop - 1, columns).round()
    ]


def grid_tests(points: list, past_lags: int, action_lags: int, sensors: tuple = ()) -> tuple:
    """The tests a fitted tree may use: saccades to the FOA centres ``points`` (a
    :func:`grid_points` grid), the same FOAs ``1..past_lags`` percepts back, the actions
    ``1..action_lags`` decisions back, then ``sensors``."""
    now = [SaccadeTest(x, y) for x, y in points]
    past = [PastSaccadeTest(x, y, lag) for lag in range(1, past_lags + 1) for x, y in points]
    actions = [HistoryTest(lag, "action") for lag in range(1, action_lags + 1)]
    return tuple(now + past + actions + list(sensors))


_FIELDS = {"rows": np.int16, "next_rows": np.int16, "actions": np.int8, "rewards": np.float32,
           "terminated": bool, "last": bool}


class Experience:
    """The newest ``capacity`` decisions of a learning run: what each test read before and
    after each decision (``rows``, ``next_rows``), the action, the reward, whether the step
    ended the episode (``terminated``) and whether it was the episode's last (``last``:
    terminated or cut by a step limit). Episodes are kept as they come and joined into
    these arrays only when read (once per fit), not copied again at every episode."""

    def __init__(self, n_tests: int, capacity: int):
        if int(capacity) != capacity or capacity < 1:
            raise ValueError(f"the experience must hold at least one decision, got {capacity!r}")
        self.n_tests, self.capacity = int(n_tests), int(capacity)
        self._episodes: deque[dict] = deque()  # oldest first, each {field: array}
        self._size = 0  # decisions in _episodes
        self._joined: dict | None = None

    def add(self, rows, actions, rewards, terminated: bool) -> None:
        """One episode: ``rows`` are the tests' values at its ``T`` decisions and, unless it
        ended terminated, at the percept after the last one (``T + 1`` rows then)."""
        rows = np.asarray(rows, dtype=np.int16).reshape(-1, self.n_tests)
        steps = len(actions)
        if steps == 0:
            return
        if len(rows) != steps + (not terminated):
            raise ValueError(f"{steps} decisions need {steps + (not terminated)} rows, got {len(rows)}")
        after = rows[1:] if not terminated else np.vstack([rows[1:], rows[-1:]])
        ended, last = np.zeros(steps, dtype=bool), np.zeros(steps, dtype=bool)
        ended[-1], last[-1] = terminated, True
        self._append({"rows": rows[:steps], "next_rows": after,
                      "actions": np.asarray(actions, np.int8),
                      "rewards": np.asarray(rewards, np.float32), "terminated": ended, "last": last})

    def _append(self, episode: dict) -> None:
        self._episodes.append(episode)
        self._size += len(episode["actions"])
        while self._size - len(self._episodes[0]["actions"]) >= self.capacity:
            self._size -= len(self._episodes.popleft()["actions"])  # wholly older than the bound
        self._joined = None

    def _arrays(self) -> dict:
        if self._joined is None:
            empty = {"rows": (0, self.n_tests), "next_rows": (0, self.n_tests)}
            self._joined = {
                name: np.concatenate(
                    [episode[name] for episode in self._episodes]
                    or [np.zeros(empty.get(name, 0), dtype)]
                )[-self.capacity:]
                for name, dtype in _FIELDS.items()
            }
        return self._joined

    rows = property(lambda self: self._arrays()["rows"])
    next_rows = property(lambda self: self._arrays()["next_rows"])
    actions = property(lambda self: self._arrays()["actions"])
    rewards = property(lambda self: self._arrays()["rewards"])
    terminated = property(lambda self: self._arrays()["terminated"])
    last = property(lambda self: self._arrays()["last"])

    def select(self, columns) -> Experience:
        """The same decisions with only the tests ``columns`` (indices into the rows)."""
        arrays = dict(self._arrays())
        arrays["rows"], arrays["next_rows"] = arrays["rows"][:, columns], arrays["next_rows"][:, columns]
        return Experience._of(len(columns), self.capacity, arrays)

    @classmethod
    def _of(cls, n_tests: int, capacity: int, arrays: dict) -> Experience:
        experience = cls(n_tests, capacity)
        if len(arrays["actions"]):
            experience._append(arrays)
        return experience

    def __len__(self) -> int:
        return min(self._size, self.capacity)

    def to_dict(self) -> dict:
        return {"n_tests": self.n_tests, "capacity": self.capacity,
                **{name: array.tolist() for name, array in self._arrays().items()}}

    @classmethod
    def from_dict(cls, data: dict) -> Experience:
        n_tests = int(data["n_tests"])
        arrays = {name: np.asarray(data[name], dtype=dtype) for name, dtype in _FIELDS.items()}
        for name in ("rows", "next_rows"):
            arrays[name] = arrays[name].reshape(-1, n_tests)
        return cls._of(n_tests, int(data["capacity"]), arrays)


@dataclass
class _Node:
    items: np.ndarray
    q: np.ndarray  # Q(s, .) of the node as a leaf
    column: int = -1
    children: dict | None = None  # value -> node index
    counts: dict | None = None  # value -> items sent there (the default child's include the rare values')


class _Grower:
    """One regression tree over integer test values (``NULL`` allowed) and per-action targets."""

    def __init__(self, values: np.ndarray, actions: np.ndarray, n_actions: int,
                 max_leaves: int, min_items: int):
        self.values = values.astype(np.int64) - NULL  # NULL -> 0
        self.n_values = int(self.values.max()) + 1 if values.size else 1
        self.actions, self.n_actions = actions.astype(np.int64), n_actions
        self.max_leaves, self.min_items = max_leaves, min_items

    def grow(self, targets: np.ndarray) -> list[_Node]:
        self.targets = targets
        root = _Node(np.arange(len(targets)), np.zeros(self.n_actions))
        root.q = self._means(root.items, root.q)
        nodes, best = [root], {0: self._best(root.items)}
        leaves = 1
        while leaves < self.max_leaves:
            splittable = [(gain, -index) for index, (gain, _) in best.items() if gain > 1e-12]
            if not splittable:
                break
            _, negative = max(splittable)
            index = -negative
            _, column = best.pop(index)
            node = nodes[index]
            node.column, node.children, node.counts = column, {}, {}
            read = self.values[node.items, column]
            observed, counts = np.unique(read, return_counts=True)
            kept = observed[counts >= self.min_items]
            default = observed[np.argmax(counts)]  # the commonest value, first on ties
            routed = np.where(np.isin(read, kept), read, default)
            for value in kept:
                items = node.items[routed == value]
                child = _Node(items, self._means(items, node.q))
                node.children[int(value) + NULL] = len(nodes)
                node.counts[int(value) + NULL] = int(items.size)
                best[len(nodes)] = self._best(items)
                nodes.append(child)
            leaves += len(kept) - 1
        return nodes

    def _means(self, items: np.ndarray, fallback: np.ndarray) -> np.ndarray:
        sums = np.bincount(self.actions[items], self.targets[items], self.n_actions)
        counts = np.bincount(self.actions[items], minlength=self.n_actions)
        return np.where(counts > 0, sums / np.maximum(counts, 1), fallback)

    def _best(self, items: np.ndarray) -> tuple[float, int]:
        """The largest decrease of the per-action squared error a split of ``items`` gives, and
        its column (-1 if none leaves two children of ``min_items`` items)."""
        if items.size < 2 * self.min_items:
            return 0.0, -1
        n_columns = self.values.shape[1]
        cells = self.n_values * self.n_actions
        keys = (self.values[items] * self.n_actions + self.actions[items, None]
                + np.arange(n_columns) * cells).ravel()
        y = np.repeat(self.targets[items], n_columns)
        shape = (n_columns, self.n_values, self.n_actions)
        counts = np.bincount(keys, minlength=n_columns * cells).reshape(shape).astype(np.float64)
        sums = np.bincount(keys, y, n_columns * cells).reshape(shape)
        per_value = counts.sum(axis=2)  # columns x values
        # rare values join the commonest value's child (as at traversal)
        default = per_value.argmax(axis=1)
        rare = (per_value < self.min_items) & (per_value > 0)
        rows = np.arange(n_columns)
        moved_counts = (counts * rare[:, :, None]).sum(axis=1)
        moved_sums = (sums * rare[:, :, None]).sum(axis=1)
        counts[rare], sums[rare] = 0.0, 0.0
        counts[rows, default] += moved_counts
        sums[rows, default] += moved_sums
        # squared error about each child's per-action means: sum y^2 - sum_cells S^2 / C
        explained = (sums**2 / np.maximum(counts, 1.0)).sum(axis=(1, 2))
        parent_sums = sums.sum(axis=1)[0]
        parent_counts = counts.sum(axis=1)[0]
        before = (parent_sums**2 / np.maximum(parent_counts, 1.0)).sum()
        children = ((counts.sum(axis=2)) > 0).sum(axis=1)
        gains = np.where(children >= 2, explained - before, 0.0)
        column = int(np.argmax(gains))
        return float(gains[column]), (column if gains[column] > 0 else -1)


def targets(experience: Experience, next_values: np.ndarray, discount: float,
            lam: float = 0.0) -> np.ndarray:
    """Each decision's target: ``r + gamma V(s')`` (``r`` at a terminal step), or with ``lam``
    above 0 the lambda-return, computed back from each episode's last decision (which
    bootstraps on ``V(s')`` alone unless it ended the episode)."""
    rewards = experience.rewards.astype(np.float64)
    one_step = rewards + discount * (~experience.terminated) * next_values
    if lam == 0:
        return one_step
    found = one_step.copy()
    for t in range(len(found) - 2, -1, -1):
        if not experience.last[t]:
            found[t] = rewards[t] + discount * ((1 - lam) * next_values[t] + lam * found[t + 1])
    return found


def fit(experience: Experience, tests: tuple, n_actions: int, discount: float, max_leaves: int,
        min_items: int, iterations: int, previous: tuple | None = None, lam: float = 0.0):
    """Fitted Q iteration on ``experience``: ``(tree, q_table)`` after ``iterations`` rounds of
    targets (:func:`targets`, with ``lam``) and regrown trees. ``previous`` is the last fit's
    ``(tree, q_table)``, whose values give the first targets (a warm start); without it they
    are the rewards alone."""
    grower = _Grower(experience.rows, experience.actions, n_actions, max_leaves, min_items)

    def next_values(tree: SaccadeTree, q_table: QTable) -> np.ndarray:
        """``max_a Q(s', a)`` of each decision's next percept, through ``tree``."""
        worth = np.zeros(max(tree.nodes) + 1)
        for leaf in tree.leaves():
            worth[leaf] = q_table.value(leaf)
        return worth[leaves_of(tree, tests, experience.next_rows)]

    values = np.zeros(len(experience)) if previous is None else next_values(*previous)
    for _ in range(iterations):
        tree, q_table = _to_tree(grower.grow(targets(experience, values, discount, lam)), tests, n_actions)
        values = next_values(tree, q_table)
    return tree, q_table


def leaves_of(tree: SaccadeTree, tests: tuple, rows: np.ndarray) -> np.ndarray:
    """The leaf of ``tree`` each row of test values reaches (the tree's tests among ``tests``),
    edge by edge as :meth:`SaccadeTree.traverse` takes them (:meth:`SaccadeTree.child_key`)."""
    column = {test: index for index, test in enumerate(tests)}
    reached = np.full(len(rows), tree.root, dtype=np.int64)
    for node_id in tree.level_order():  # parents before their children
        node = tree.nodes[node_id]
        if node.is_leaf:
            continue
        here = np.flatnonzero(reached == node_id)
        read = rows[here, column[node.test]]
        for value in np.unique(read):
            reached[here[read == value]] = node.children[tree.child_key(node, int(value))]
    return reached


def _to_tree(nodes: list[_Node], tests: tuple, n_actions: int) -> tuple[SaccadeTree, QTable]:
    tree, q_table = SaccadeTree(), QTable(n_actions)
    ids = {0: tree.root}
    for index, node in enumerate(nodes):
        if node.children is None:
            q_table.row(ids[index])[:] = node.q
            continue
        children = tree.split(ids[index], tests[node.column], node.counts)
        for key, child_id in zip(sorted(node.children), children, strict=True):
            ids[node.children[key]] = child_id
    return tree, q_table
