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

from dataclasses import dataclass

import numpy as np

from learner.foa import valid_centre_ranges
from learner.history import NULL
from learner.qtable import QTable
from learner.tree import HistoryTest, PastSaccadeTest, SaccadeTest, SaccadeTree


def grid_tests(width: int, height: int, radius: int, grid: tuple, past_lags: int,
               action_lags: int, sensors: tuple = ()) -> tuple:
    """The tests a fitted tree may use: saccades to a ``columns x rows`` grid of FOA centres
    spread evenly over the centres a FOA fits at, the same FOAs ``1..past_lags`` percepts
    back, the actions ``1..action_lags`` decisions back, then ``sensors``."""
    columns, rows = grid
    xs, ys = valid_centre_ranges(width, height, radius)
    points = [
        (int(x), int(y))
        for y in np.linspace(ys.start, ys.stop - 1, rows).round()
        for x in np.linspace(xs.start, xs.stop - 1, columns).round()
    ]
    now = [SaccadeTest(x, y) for x, y in points]
    past = [PastSaccadeTest(x, y, lag) for lag in range(1, past_lags + 1) for x, y in points]
    actions = [HistoryTest(lag, "action") for lag in range(1, action_lags + 1)]
    return tuple(now + past + actions + list(sensors))


class Experience:
    """The newest ``capacity`` decisions of a learning run: what each test read before and
    after each decision, the action, the reward and whether the step ended the episode."""

    def __init__(self, n_tests: int, capacity: int):
        if int(capacity) != capacity or capacity < 1:
            raise ValueError(f"the experience must hold at least one decision, got {capacity!r}")
        self.n_tests, self.capacity = int(n_tests), int(capacity)
        self.rows = np.zeros((0, n_tests), dtype=np.int16)
        self.next_rows = np.zeros((0, n_tests), dtype=np.int16)
        self.actions = np.zeros(0, dtype=np.int8)
        self.rewards = np.zeros(0, dtype=np.float32)
        self.terminated = np.zeros(0, dtype=bool)
        self.last = np.zeros(0, dtype=bool)  # the episode's last decision (terminated or cut)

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
        self.rows = np.vstack([self.rows, rows[:steps]])[-self.capacity:]
        self.next_rows = np.vstack([self.next_rows, after])[-self.capacity:]
        self.actions = np.concatenate([self.actions, np.asarray(actions, np.int8)])[-self.capacity:]
        self.rewards = np.concatenate([self.rewards, np.asarray(rewards, np.float32)])[-self.capacity:]
        self.terminated = np.concatenate([self.terminated, ended])[-self.capacity:]
        self.last = np.concatenate([self.last, last])[-self.capacity:]

    def select(self, columns) -> Experience:
        """The same decisions with only the tests ``columns`` (indices into the rows)."""
        chosen = Experience(len(columns), self.capacity)
        for name in _FIELDS:
            setattr(chosen, name, getattr(self, name))
        chosen.rows, chosen.next_rows = self.rows[:, columns], self.next_rows[:, columns]
        return chosen

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def nbytes(self) -> int:
        return sum(getattr(self, name).nbytes for name in _FIELDS)

    def to_dict(self) -> dict:
        return {"n_tests": self.n_tests, "capacity": self.capacity,
                **{name: getattr(self, name).tolist() for name in _FIELDS}}

    @classmethod
    def from_dict(cls, data: dict) -> Experience:
        experience = cls(int(data["n_tests"]), int(data["capacity"]))
        for name, dtype in _FIELDS.items():
            setattr(experience, name, np.asarray(data[name], dtype=dtype))
        experience.rows = experience.rows.reshape(-1, experience.n_tests)
        experience.next_rows = experience.next_rows.reshape(-1, experience.n_tests)
        return experience


_FIELDS = {"rows": np.int16, "next_rows": np.int16, "actions": np.int8, "rewards": np.float32,
           "terminated": bool, "last": bool}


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


def route(nodes: list[_Node], values: np.ndarray) -> np.ndarray:
    """The leaf (node index) each row of test ``values`` reaches; a value without a child
    goes to the most-visited one (the first on ties), as :meth:`SaccadeTree.child_key`."""
    reached = np.zeros(len(values), dtype=np.int64)
    for index, node in enumerate(nodes):  # parents come before their children
        if node.children is None:
            continue
        here = np.flatnonzero(reached == index)
        if here.size == 0:
            continue
        default = node.children[max(sorted(node.children), key=node.counts.get)]
        read = values[here, node.column]
        target = np.full(here.size, default)
        for value, child in node.children.items():
            target[read == value] = child
        reached[here] = target
    return reached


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
    if previous is None:
        next_values = np.zeros(len(experience))
    else:
        tree, q_table = previous
        next_values = np.array([q_table.value(leaf) for leaf in leaves_of(tree, tests, experience.next_rows)])
    for _ in range(iterations):
        nodes = grower.grow(targets(experience, next_values, discount, lam))
        leaf_values = np.array([node.q.max() for node in nodes])
        next_values = leaf_values[route(nodes, experience.next_rows)]
    return _to_tree(nodes, tests, n_actions)


def leaves_of(tree: SaccadeTree, tests: tuple, rows: np.ndarray) -> list[int]:
    """The leaf of ``tree`` each row of test values reaches (the tree's tests among ``tests``)."""
    column = {test: index for index, test in enumerate(tests)}
    leaves = []
    for row in rows:
        node = tree.nodes[tree.root]
        while not node.is_leaf:
            node = tree.nodes[node.children[tree.child_key(node, int(row[column[node.test]]))]]
        leaves.append(node.id)
    return leaves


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
