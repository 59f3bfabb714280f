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

import base64
import binascii
import heapq
import json
import zlib
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from learner.foa import valid_centre_ranges
from learner.history import NULL
from learner.jsonable import read_json_file, write_atomically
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


def grid_row(percept, points: list, past_lags: int, tests: tuple) -> list[int]:
    """What each of :func:`grid_tests`' ``tests`` (over ``points`` and ``past_lags``) reads in
    ``percept``, in their order: the grid's words now and in the past percepts (each read
    once, at its own decision), ``NULL`` before the episode start, then the other tests."""
    row = percept.words_at(points)
    for lag in range(1, past_lags + 1):
        past = percept.history.percept(lag)
        row += [NULL] * len(points) if past is None else past.words_at(points)
    return row + [test.read(percept) for test in tests[len(row):]]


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

    def with_capacity(self, capacity: int) -> Experience:
        """The same decisions (the newest ``capacity`` of them) in an experience of that bound."""
        return Experience._of(self.n_tests, capacity, {
            name: array[-capacity:] for name, array in self._arrays().items()
        })

    def save(self, path) -> Path:
        """Write :meth:`to_dict` as JSON, atomically (a run's ``experience.json``)."""
        return write_atomically(Path(path), json.dumps({"format": EXPERIENCE_FORMAT, **self.to_dict()}))

    @classmethod
    def load(cls, path) -> Experience:
        """Read :meth:`save`'s file; a corrupt one raises ``ValueError`` naming it."""
        def checked(data: dict) -> Experience:
            if data.get("format") != EXPERIENCE_FORMAT:
                raise ValueError(f"it is not a {EXPERIENCE_FORMAT!r} file")
            return cls.from_dict(data)

        return read_json_file(path, "experience", "move it away to start from none", checked)

    @classmethod
    def _of(cls, n_tests: int, capacity: int, arrays: dict) -> Experience:
        experience = cls(n_tests, capacity)
        if len(arrays["actions"]):
            experience._append(arrays)
        return experience

    def __len__(self) -> int:
        return min(self._size, self.capacity)

    def to_dict(self) -> dict:
        """The decisions as JSON: each array's bytes deflated and in base64 (a checkpoint
        carries up to 100 000 decisions of 97 tests; as lists of numbers they took seconds
        to write at every iteration)."""
        return {"n_tests": self.n_tests, "capacity": self.capacity, "encoding": PACKED,
                **{name: _pack(array, _FIELDS[name]) for name, array in self._arrays().items()}}

    @classmethod
    def from_dict(cls, data: dict) -> Experience:
        """Read :meth:`to_dict`'s dict, or the lists of numbers that earlier checkpoints hold."""
        n_tests = int(data["n_tests"])
        if data.get("encoding") == PACKED:
            arrays = {name: _unpack(data[name], dtype) for name, dtype in _FIELDS.items()}
        elif "encoding" in data:
            raise ValueError(f"the experience's encoding is {data['encoding']!r}, not {PACKED!r}")
        else:
            arrays = {name: np.asarray(data[name], dtype=dtype) for name, dtype in _FIELDS.items()}
        for name in ("rows", "next_rows"):
            arrays[name] = arrays[name].reshape(-1, n_tests)
        if len({len(array) for array in arrays.values()}) > 1:
            raise ValueError("the experience's arrays hold different numbers of decisions")
        return cls._of(n_tests, int(data["capacity"]), arrays)


#: The ``format`` of :meth:`Experience.save`'s file.
EXPERIENCE_FORMAT = "saccade-tree-experience"

#: How :meth:`Experience.to_dict` writes an array: its little-endian bytes, zlib, base64.
PACKED = "zlib-base64"


def _pack(array: np.ndarray, dtype) -> str:
    raw = np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()
    return base64.b64encode(zlib.compress(raw, 1)).decode("ascii")


def _unpack(text: str, dtype) -> np.ndarray:
    try:
        raw = zlib.decompress(base64.b64decode(text, validate=True))
    except (zlib.error, binascii.Error, TypeError) as error:
        raise ValueError(f"an experience array is not {PACKED} ({error})") from error
    dtype = np.dtype(dtype).newbyteorder("<")
    if len(raw) % dtype.itemsize:
        raise ValueError(f"an experience array holds {len(raw)} bytes, not whole {dtype} items")
    return np.frombuffer(raw, dtype=dtype).astype(np.dtype(dtype).newbyteorder("="))


@dataclass
class _Node:
    items: np.ndarray
    q: np.ndarray  # Q(s, .) of the node as a leaf
    column: int = -1
    children: dict | None = None  # value -> node index
    counts: dict | None = None  # value -> items sent there (the default child's include the rare values')


class _Grower:
    """One regression tree over integer test values (``NULL`` allowed) and per-action targets.

    Every test's (value, action) cell of a decision is found once (``keys``); the children
    of a split are scored together, one ``bincount`` a child over its decisions' keys (each
    cell's targets added in the order of the decisions) and the gains of all of them in one
    set of array operations."""

    def __init__(self, values: np.ndarray, actions: np.ndarray, n_actions: int,
                 max_leaves: int, min_items: int):
        values = values.astype(np.int64) - NULL  # NULL -> 0
        self.values = values
        self.n_values = int(values.max()) + 1 if values.size else 1
        self.actions, self.n_actions = actions.astype(np.int64), n_actions
        self.max_leaves, self.min_items = max_leaves, min_items
        self.n_columns = values.shape[1]
        self.cells = self.n_values * n_actions  # a column's (value, action) cells
        # each decision's cell in every column's table, the columns' tables side by side
        self.keys = (values * n_actions + self.actions[:, None]
                     + np.arange(self.n_columns) * self.cells)

    def grow(self, targets: np.ndarray) -> list[_Node]:
        self.targets = targets
        everything = np.arange(len(targets))
        root = _Node(everything, self._means([everything], np.zeros(self.n_actions))[0])
        nodes = [root]
        # the leaves that a split would improve, the largest gain first (the first node on ties)
        splittable = self._splittable([], 0, self._best([everything]))
        leaves = 1
        while leaves < self.max_leaves and splittable:
            _, index, column = heapq.heappop(splittable)
            node = nodes[index]
            node.column, node.children, node.counts = column, {}, {}
            read = self.values[node.items, column]
            observed, counts = np.unique(read, return_counts=True)
            kept = observed[counts >= self.min_items]
            default = observed[np.argmax(counts)]  # the commonest value, first on ties
            routed = np.where(np.isin(read, kept), read, default)
            groups = [node.items[routed == value] for value in kept]
            self._splittable(splittable, len(nodes), self._best(groups))
            for value, items, q in zip(kept, groups, self._means(groups, node.q), strict=True):
                node.children[int(value) + NULL] = len(nodes)
                node.counts[int(value) + NULL] = int(items.size)
                nodes.append(_Node(items, q))
            leaves += len(kept) - 1
        return nodes

    @staticmethod
    def _splittable(heap: list, first: int, found: list) -> list:
        """``heap`` with the nodes ``first, first + 1, ...`` whose ``found`` gain is worth a split."""
        for index, (gain, column) in enumerate(found, start=first):
            if gain > 1e-12:
                heapq.heappush(heap, (-gain, index, column))
        return heap

    def _means(self, groups: list, fallback: np.ndarray) -> np.ndarray:
        """Each group's mean target per action (``fallback``'s where it has none), a row a group."""
        items, n_actions = np.concatenate(groups), self.n_actions
        keys = (np.repeat(np.arange(len(groups)) * n_actions, [group.size for group in groups])
                + self.actions[items])
        size = len(groups) * n_actions
        sums = np.bincount(keys, self.targets[items], size).reshape(-1, n_actions)
        counts = np.bincount(keys, minlength=size).reshape(-1, n_actions)
        return np.where(counts > 0, sums / np.maximum(counts, 1), fallback)

    def _best(self, groups: list) -> list[tuple[float, int]]:
        """For each group of items: the largest decrease of the per-action squared error a
        split of it gives, and its column (-1 if none leaves two children of ``min_items``
        items, or the group is smaller than two such children)."""
        found = [(0.0, -1)] * len(groups)
        scored = [index for index, items in enumerate(groups) if items.size >= 2 * self.min_items]
        if not scored:
            return found
        groups = [groups[index] for index in scored]
        items, k, n_columns = np.concatenate(groups), len(groups), self.n_columns
        block = n_columns * self.cells
        keys = np.take(self.keys, items, axis=0).ravel()
        y = np.repeat(self.targets[items], n_columns)
        bounds = np.cumsum([0] + [group.size * n_columns for group in groups]).tolist()
        spans = [slice(start, end) for start, end in zip(bounds, bounds[1:], strict=False)]
        shape = (k, n_columns, self.n_values, self.n_actions)
        counts = np.stack([np.bincount(keys[span], minlength=block) for span in spans]).reshape(shape)
        sums = np.stack([np.bincount(keys[span], y[span], block) for span in spans]).reshape(shape)
        per_value = counts.sum(axis=3)  # groups x columns x values
        counts = counts.astype(np.float64)
        # rare values join the commonest value's child (as at traversal); a split needs two
        # values that are not rare
        rare = (per_value < self.min_items) & (per_value > 0)
        if rare.any():  # (moving nothing would add zeros: the same numbers)
            moved_counts = (counts * rare[..., None]).sum(axis=2)
            moved_sums = (sums * rare[..., None]).sum(axis=2)
            counts[rare], sums[rare] = 0.0, 0.0
            at = (np.arange(k)[:, None], np.arange(n_columns)[None, :], per_value.argmax(axis=2))
            counts[at] += moved_counts
            sums[at] += moved_sums
        explained, before = self._explained(sums, counts)
        splits = (per_value >= max(self.min_items, 1)).sum(axis=2) >= 2
        gains = np.where(splits, explained - before[:, None], 0.0)
        columns = gains.argmax(axis=1)
        for index, gain, column in zip(scored, gains[np.arange(k), columns], columns, strict=True):
            found[index] = (float(gain), int(column) if gain > 0 else -1)
        return found


    @staticmethod
    def _explained(sums: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What each split (group x column) explains and what each group's leaf explains, as
        ``sum_cells S^2 / C`` (the squared error about each child's per-action means is then
        ``sum y^2`` less it); ``sums`` and ``counts`` are the (value, action) cells'."""
        explained = (sums**2 / np.maximum(counts, 1.0)).sum(axis=(2, 3))
        parent_sums = sums[:, 0].sum(axis=1)  # any column's cells hold every decision
        parent_counts = counts[:, 0].sum(axis=1)
        before = (parent_sums**2 / np.maximum(parent_counts, 1.0)).sum(axis=1)
        return explained, before


class LabelGrower(_Grower):
    """One classification tree with the Saccade-Tree's multiway splits, grown best first by
    the weighted Gini decrease: the student of :mod:`learner.teacher` (VIPER's extraction,
    Bastani et al. 2018). ``labels`` take the place of the actions and the weights that of
    the targets, so a (value, label) cell sums the weights of its decisions; a child's Gini
    impurity times its weight ``W`` is ``W - sum_k W_k^2 / W``."""

    @staticmethod
    def _explained(sums: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        weights = sums.sum(axis=3)  # groups x columns x values
        explained = ((sums**2).sum(axis=3) / np.maximum(weights, 1e-12)).sum(axis=2)
        parent = sums[:, 0].sum(axis=1)  # groups x labels
        before = (parent**2).sum(axis=1) / np.maximum(parent.sum(axis=1), 1e-12)
        return explained, before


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
    # steps to the end of each decision's episode (the kept experience ends with one); the
    # decisions at k steps from their end, all episodes at once, after those at k - 1
    ends = np.flatnonzero(experience.last[:-1]).tolist() + [len(found) - 1]
    to_end = np.asarray(ends)[np.searchsorted(ends, np.arange(len(found)))] - np.arange(len(found))
    for k in range(1, int(to_end.max(initial=0)) + 1):
        t = np.flatnonzero(to_end == k)
        found[t] = rewards[t] + discount * ((1 - lam) * next_values[t] + lam * found[t + 1])
    return found


def fit(experience: Experience, tests: tuple, n_actions: int, discount: float, max_leaves: int,
        min_items: int, iterations: int, previous: tuple | None = None, lam: float = 0.0):
    """Fitted Q iteration on ``experience``: ``(tree, q_table)`` after ``iterations`` rounds of
    targets (:func:`targets`, with ``lam``) and regrown trees. ``previous`` is the last fit's
    ``(tree, q_table)``, whose values give the first targets (a warm start); without it they
    are the rewards alone."""
    grower = _Grower(experience.rows, experience.actions, n_actions, max_leaves, min_items)
    values = (np.zeros(len(experience)) if previous is None
              else tree_values(*previous, tests, experience.next_rows))
    for _ in range(iterations):
        tree, q_table = to_tree(grower.grow(targets(experience, values, discount, lam)), tests, n_actions)
        values = tree_values(tree, q_table, tests, experience.next_rows)
    return tree, q_table


def tree_values(tree: SaccadeTree, q_table: QTable, tests: tuple, rows: np.ndarray) -> np.ndarray:
    """``max_a Q(s, a)`` of each row of test values, through ``tree`` (e.g. of each
    decision's next percept: the values its targets bootstrap on)."""
    worth = np.zeros(max(tree.nodes) + 1)
    for leaf in tree.leaves():
        worth[leaf] = q_table.value(leaf)
    return worth[leaves_of(tree, tests, rows)]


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


def to_tree(nodes: list[_Node], tests: tuple, n_actions: int) -> tuple[SaccadeTree, QTable]:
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
