"""The Saccade-Tree (paper section II.B; choices in docs/algorithm.md, 'The tree').

An internal node holds one test and a child per value observed at it:

- :class:`SaccadeTest`: look at the FOA centred at ``(x, y)``; the value is the
  word there, ``0..|T|`` with ``|T|`` meaning EMPTY;
- :class:`AnchoredSaccadeTest` (section V's proposal): the same, at an offset
  ``(dx, dy)`` from the image's salient anchor (:mod:`learner.anchor`);
- :class:`HistoryTest` (section III.B): the action taken ``lag`` steps ago, or
  the state reached ``lag`` steps ago, ``NULL`` before the episode start. A
  state test's children are keyed by node ids: its value is "the child node
  whose subtree held the state at that lag", found by walking up from the
  recorded leaf, so the test keeps its meaning when those leaves are split;
- :class:`PastSaccadeTest` (U-Tree's memory of past observations): the word at
  the FOA ``(x, y)`` of the percept ``lag`` steps ago, ``NULL`` before the
  episode start: what the robot saw, not only what it did;
- :class:`PresenceTest` (the RLVC baseline): does word ``w`` occur anywhere in
  the image (1) or not (0);
- :class:`EqualsTest` (``AgentConfig.binary_splits``): does another test read one
  given value (1) or any other (0): a split into two children, as a binary decision
  tree's test on one-hot words, instead of a child per value.

Traversal from the root gives the leaf (the state) and the scanpath: the FOA
centres where the saccades really looked, in pixels. A value
never seen at a node during training goes to that node's most-visited child.
Node ids are stable (a split keeps the leaf's id on the new internal node);
leaves are numbered in level order for the SRI of eq. 9.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from learner.history import NULL


@dataclass(frozen=True)
class SaccadeTest:
    """Saccade to the FOA centred at pixel ``(x, y)`` and read its word."""

    x: int
    y: int

    kind = "saccade"

    def foa(self, percept) -> tuple[int, int]:
        """The FOA centre in ``percept``'s image: always ``(x, y)``."""
        return self.x, self.y

    def read(self, percept) -> int:
        return percept.word(self.x, self.y)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "x": self.x, "y": self.y}


@dataclass(frozen=True)
class AnchoredSaccadeTest:
    """Saccade to the FOA at offset ``(dx, dy)`` from the image's anchor and read its word.

    The FOA centre is ``anchor + (dx, dy)``, or with ``similarity`` the offset turned
    and scaled with the anchor's orientation and scale (:meth:`learner.anchor.Anchor.place`),
    clipped to the centres that keep the FOA inside the image.
    """

    dx: int
    dy: int
    similarity: bool = False

    kind = "anchored"

    def foa(self, percept) -> tuple[int, int]:
        """The FOA centre in ``percept``'s image, in pixels."""
        return percept.anchored_centre(self.dx, self.dy, self.similarity)

    def read(self, percept) -> int:
        return percept.word(*self.foa(percept))

    def to_dict(self) -> dict:
        return {"kind": self.kind, "dx": self.dx, "dy": self.dy, "similarity": self.similarity}


SACCADE_TESTS = (SaccadeTest, AnchoredSaccadeTest)
"""The tests that look at a FOA (and so belong to the scanpath)."""


@dataclass(frozen=True)
class HistoryTest:
    """The action (``of="action"``) or state (``of="state"``) ``lag`` steps ago (eq. 7)."""

    lag: int
    of: str

    kind = "history"

    def __post_init__(self):
        if self.of not in ("action", "state"):
            raise ValueError(f"a history test reads 'action' or 'state', got {self.of!r}")
        if self.lag < 1:
            raise ValueError(f"history lag must be >= 1, got {self.lag!r}")

    def read(self, percept) -> int:
        history = percept.history
        return history.action(self.lag) if self.of == "action" else history.state(self.lag)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "lag": self.lag, "of": self.of}


@dataclass(frozen=True)
class PastSaccadeTest:
    """The word at the FOA centred at ``(x, y)`` of the image seen ``lag`` decisions ago.

    Section III.B's history holds actions and states; this test reads what a FOA of a
    past percept showed (the memory of observations of McCallum's U-Tree), ``NULL``
    before the episode start. It looks at no FOA of the current image, so it is not
    part of the scanpath; the past image's words are read once (memoised in its
    :class:`learner.percept.Percept`) and counted in the perception cost as any FOA.
    """

    x: int
    y: int
    lag: int

    kind = "past-saccade"

    def __post_init__(self):
        if self.lag < 1:
            raise ValueError(f"a past saccade's lag must be >= 1, got {self.lag!r}")

    def read(self, percept) -> int:
        past = percept.history.percept(self.lag)
        return NULL if past is None else past.word(self.x, self.y)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "x": self.x, "y": self.y, "lag": self.lag}


@dataclass(frozen=True)
class PresenceTest:
    """RLVC's test: does codeword ``word`` occur anywhere in the image."""

    word: int

    kind = "presence"

    def read(self, percept) -> int:
        return int(self.word in percept.bag_of_words())

    def to_dict(self) -> dict:
        return {"kind": self.kind, "word": self.word}


@dataclass(frozen=True)
class SensorTest:
    """Read the robot's own range sensor ``index`` (an entry of a vector observation such
    as the e-puck's IR distances) and bin it at ``bins_mm`` (millimetres, ascending): the
    value is how many bins lie at or below the reading, ``0..len(bins_mm)``. Not in the
    paper: the "other information" of its section III.E, offered beside the saccades
    when ``AgentConfig.sensor_indices`` names sensors (docs/algorithm.md, 'Sensor tests')."""

    index: int
    bins_mm: tuple

    kind = "sensor"

    def __post_init__(self):
        if self.index < 0 or not self.bins_mm or list(self.bins_mm) != sorted(self.bins_mm):
            raise ValueError(
                f"a sensor test needs an index >= 0 and ascending bins, got {self.index}, {self.bins_mm}"
            )

    def read(self, percept) -> int:
        reading_mm = 1000.0 * float(percept.reading(self.index))
        return sum(reading_mm >= edge for edge in self.bins_mm)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "index": self.index, "bins_mm": list(self.bins_mm)}


@dataclass(frozen=True)
class EqualsTest:
    """Does ``test`` read ``value`` (1) or another value (0)? Splits a leaf in two: the
    items where a FOA shows word ``value`` (or the previous action was ``value``) and all
    the others, so the others stay together to be split further, where a child per value
    (the paper's split) leaves each of up to ``|T| + 1`` children with a share of the
    memory. Not in the paper (docs/algorithm.md, 'Binary splits'). ``foa`` and the word
    read are the wrapped saccade's, for the scanpath."""

    test: object
    value: int

    kind = "equals"

    def __post_init__(self):
        if is_state_test(self.test) or isinstance(self.test, EqualsTest):
            raise ValueError(f"an equals test cannot wrap {self.test!r}")

    def foa(self, percept) -> tuple[int, int]:
        return self.test.foa(percept)

    def read(self, percept) -> int:
        return int(self.test.read(percept) == self.value)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "value": self.value, "test": self.test.to_dict()}


def saccade_of(test):
    """The saccade a test looks through (itself, or the one an equals test wraps), else None."""
    inner = test.test if isinstance(test, EqualsTest) else test
    return inner if isinstance(inner, SACCADE_TESTS) else None


def test_from_dict(data: dict):
    """Inverse of ``test.to_dict()``."""
    kind = data.get("kind")
    if kind == "equals":
        return EqualsTest(test_from_dict(data["test"]), int(data["value"]))
    if kind == "saccade":
        return SaccadeTest(int(data["x"]), int(data["y"]))
    if kind == "anchored":
        return AnchoredSaccadeTest(int(data["dx"]), int(data["dy"]), bool(data["similarity"]))
    if kind == "history":
        return HistoryTest(int(data["lag"]), str(data["of"]))
    if kind == "past-saccade":
        return PastSaccadeTest(int(data["x"]), int(data["y"]), int(data["lag"]))
    if kind == "presence":
        return PresenceTest(int(data["word"]))
    if kind == "sensor":
        return SensorTest(int(data["index"]), tuple(int(b) for b in data["bins_mm"]))
    raise ValueError(f"unknown test kind {kind!r} in {data!r}")


def is_state_test(test) -> bool:
    return isinstance(test, HistoryTest) and test.of == "state"


@dataclass
class Node:
    """A node of the tree; a leaf while ``test`` is None."""

    id: int
    parent: int | None
    depth: int
    test: object | None = None
    children: dict[int, int] = field(default_factory=dict)  # value -> child id
    visits: dict[int, int] = field(default_factory=dict)  # value -> traversals into that child
    candidates: tuple = ()  # a leaf's candidate tests (q saccades + 2n history tests)

    @property
    def is_leaf(self) -> bool:
        return self.test is None


@dataclass(frozen=True)
class Traversal:
    """Where one traversal went: the leaf, the FOAs visited in order and the words read there."""

    leaf: int
    scanpath: tuple[tuple[int, int], ...]
    words: tuple[int, ...]
    nodes: tuple[int, ...]  # every node from the root to the leaf


class SaccadeTree:
    """The tree of tests whose leaves are the agent's states."""

    def __init__(self):
        self.nodes: dict[int, Node] = {0: Node(id=0, parent=None, depth=0)}
        self.root = 0
        self._next_id = 1
        #: When a dict, :meth:`traverse` notes there each node's visit counts as they were
        #: before it first counted in it (what an episode run apart gives back and undoes).
        self.counted: dict[int, dict[int, int]] | None = None

    # -- structure -----------------------------------------------------------------
    def leaves(self) -> list[int]:
        """Leaf ids in level order (breadth first, children in order of their values)."""
        return [n for n in self.level_order() if self.nodes[n].is_leaf]

    def level_order(self) -> list[int]:
        order, queue = [], deque([self.root])
        while queue:
            node = self.nodes[queue.popleft()]
            order.append(node.id)
            queue.extend(node.children[v] for v in sorted(node.children))
        return order

    def leaf_numbers(self) -> dict[int, int]:
        """Leaf id -> its number 1..|S| in level order (the ``v`` of eq. 9)."""
        return {leaf: number for number, leaf in enumerate(self.leaves(), start=1)}

    @property
    def n_leaves(self) -> int:
        return sum(1 for node in self.nodes.values() if node.is_leaf)

    def average_depth(self) -> float:
        """Mean depth of the leaves: the paper's "average of depths of all leaves" (III.E)."""
        depths = [node.depth for node in self.nodes.values() if node.is_leaf]
        return sum(depths) / len(depths)

    def path(self, node_id: int) -> list[int]:
        """Node ids from the root down to ``node_id``."""
        path = [node_id]
        while self.nodes[path[-1]].parent is not None:
            path.append(self.nodes[path[-1]].parent)
        return path[::-1]

    def path_tests(self, node_id: int) -> list:
        """The tests on the path from the root to ``node_id`` (excluded)."""
        return [self.nodes[n].test for n in self.path(node_id)[:-1]]

    def subtree(self, node_id: int) -> list[int]:
        """``node_id`` and all its descendants."""
        found, stack = [], [node_id]
        while stack:
            node = self.nodes[stack.pop()]
            found.append(node.id)
            stack.extend(node.children.values())
        return found

    def expected(self, node_id: int, leaf_value) -> float:
        """``leaf_value(leaf)`` at a leaf; at an internal node the mean over its children
        weighted by the traversals into each (uniform where none was counted): what a state
        that has since been split is worth to a transition remembered from before the split."""
        node = self.nodes[node_id]
        if node.is_leaf:
            return float(leaf_value(node_id))
        keys = sorted(node.children)
        weights = np.array([node.visits.get(key, 0) for key in keys], dtype=np.float64)
        if weights.sum() == 0:
            weights[:] = 1.0
        values = [self.expected(node.children[key], leaf_value) for key in keys]
        return float(np.dot(weights, values) / weights.sum())

    def is_ancestor_or_self(self, ancestor: int, node_id: int) -> bool:
        while node_id is not None:
            if node_id == ancestor:
                return True
            node = self.nodes.get(node_id)
            node_id = None if node is None else node.parent
        return False

    # -- traversal -----------------------------------------------------------------
    def child_key(self, node: Node, value: int) -> int:
        """The edge a value takes: its own, by ancestry for state tests, else the most-visited one."""
        if value in node.children:
            return value
        if is_state_test(node.test) and value != NULL:
            for key in node.children:
                if key != NULL and self.is_ancestor_or_self(key, value):
                    return key
        # Unseen value: the most-visited child (first in insertion order on ties).
        return max(node.children, key=lambda v: node.visits.get(v, 0))

    def traverse(self, percept, count: bool = False) -> Traversal:
        """Run the tests from the root on ``percept`` down to a leaf.

        With ``count`` the visits of each edge taken are counted (learning only),
        which is what the unseen-value rule uses.
        """
        node = self.nodes[self.root]
        scanpath, words, visited = [], [], [node.id]
        while not node.is_leaf:
            value = node.test.read(percept)
            saccade = saccade_of(node.test)
            if saccade is not None:
                scanpath.append(saccade.foa(percept))
                # the word itself: an equals test's wrapped saccade reads it from the percept's memo
                words.append(value if saccade is node.test else saccade.read(percept))
            key = self.child_key(node, value)
            if count:
                if self.counted is not None and node.id not in self.counted:
                    self.counted[node.id] = dict(node.visits)
                node.visits[key] = node.visits.get(key, 0) + 1
            node = self.nodes[node.children[key]]
            visited.append(node.id)
        return Traversal(node.id, tuple(scanpath), tuple(words), tuple(visited))

    def foas_read(self, traversal: Traversal) -> tuple[int, int]:
        """The distinct FOAs a decision read on its path: ``(of the image, of past images)``.
        A FOA tested twice on a path (a binary tree's tests of two of its words) is read
        once; a past image's FOA is counted at every decision whose path tests it."""
        now, past = set(), set()
        for node_id in traversal.nodes[:-1]:
            test = self.nodes[node_id].test
            test = test.test if isinstance(test, EqualsTest) else test
            if isinstance(test, PastSaccadeTest):
                past.add(test)
            elif saccade_of(test) is not None:
                now.add(test)
        return len(now), len(past)

    # -- growth and pruning --------------------------------------------------------
    def split(self, leaf_id: int, test, value_counts: dict[int, int]) -> list[int]:
        """Turn a leaf into an internal node testing ``test``, one child per observed value.

        ``value_counts`` are the memory items seen with each value; they seed the
        visit counts of the new edges. Returns the new leaves' ids.
        """
        leaf = self.nodes[leaf_id]
        if not leaf.is_leaf:
            raise ValueError(f"node {leaf_id} is not a leaf")
        if not value_counts:
            raise ValueError("a split needs at least one observed value")
        leaf.test, leaf.candidates = test, ()
        children = []
        for value in sorted(value_counts):
            child = Node(id=self._next_id, parent=leaf_id, depth=leaf.depth + 1)
            self._next_id += 1
            self.nodes[child.id] = child
            leaf.children[int(value)] = child.id
            leaf.visits[int(value)] = int(value_counts[value])
            children.append(child.id)
        return children

    def collapse(self, node_id: int) -> list[int]:
        """Make an internal node a leaf again, deleting its subtree; returns the removed ids."""
        node = self.nodes[node_id]
        removed = []
        for child in node.children.values():
            removed += self._delete_subtree(child)
        node.test, node.children, node.visits, node.candidates = None, {}, {}, ()
        return removed

    def remove_child(self, node_id: int, value: int) -> list[int]:
        """Delete the edge ``value`` of an internal node with the subtree below it."""
        node = self.nodes[node_id]
        node.visits.pop(value, None)
        return self._delete_subtree(node.children.pop(value))

    def _delete_subtree(self, node_id: int) -> list[int]:
        removed = self.subtree(node_id)
        for n in removed:
            del self.nodes[n]
        return removed

    def referenced_by_state_tests(self) -> set[int]:
        """Node ids that some state-history test uses as a child key."""
        return {
            key
            for node in self.nodes.values()
            if is_state_test(node.test)
            for key in node.children
            if key != NULL
        }

    # -- persistence ---------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-ready form of the whole tree; ``from_dict`` restores it exactly."""
        return {
            "root": self.root,
            "next_id": self._next_id,
            "nodes": [
                {
                    "id": node.id,
                    "parent": node.parent,
                    "depth": node.depth,
                    "test": None if node.test is None else node.test.to_dict(),
                    "children": [[v, c] for v, c in node.children.items()],
                    "visits": [[v, n] for v, n in node.visits.items()],
                    "candidates": [t.to_dict() for t in node.candidates],
                }
                for node in (self.nodes[n] for n in sorted(self.nodes))
            ],
        }

    @classmethod
    def from_dict(cls, data: dict) -> SaccadeTree:
        tree = cls()
        tree.nodes = {}
        for item in data["nodes"]:
            node = Node(
                id=int(item["id"]),
                parent=item["parent"],
                depth=int(item["depth"]),
                test=None if item["test"] is None else test_from_dict(item["test"]),
                children={int(v): int(c) for v, c in item["children"]},
                visits={int(v): int(n) for v, n in item["visits"]},
                candidates=tuple(test_from_dict(t) for t in item["candidates"]),
            )
            tree.nodes[node.id] = node
        tree.root = int(data["root"])
        tree._next_id = int(data["next_id"])
        if tree.root not in tree.nodes:
            raise ValueError(f"the tree's root {tree.root} is not among its nodes")
        for node in tree.nodes.values():
            missing = [c for c in node.children.values() if c not in tree.nodes]
            if missing:
                raise ValueError(f"node {node.id} has children {missing} that are not in the tree")
        return tree


@dataclass(frozen=True)
class TreeChanges:
    """What learning on made of a tree (paper section III.D, Fig. 6: the tree re-learns
    after the world changes, pruning what no longer serves): :func:`tree_changes`.

    A node of the new tree is *kept* where the old tree has a node on the same path (the
    same tests answered the same way from the root) that asks the same test, or is a leaf
    there too; every other node is *new*. A *pruned* subtree is an old node whose path the
    new tree no longer has, or whose test it no longer asks there, below a kept parent; a
    *regrown* one is a new node below a kept parent (or the root, if that is new)."""

    new: frozenset[int]
    """The new tree's nodes that are not the old tree's."""
    pruned: tuple[int, ...]
    """The old tree's roots of the subtrees gone (old node ids)."""
    regrown: tuple[int, ...]
    """The new tree's roots of the subtrees grown in their place or beside them."""
    kept_leaves: int
    pruned_leaves: int
    regrown_leaves: int
    tests_kept: int
    """The distinct tests of the new tree that the old one asked too, anywhere in it: where
    the tree still looks, even where the paths to it changed."""
    tests_new: int
    """The distinct tests of the new tree the old one never asked."""

    def to_dict(self) -> dict:
        return {
            "kept_leaves": self.kept_leaves,
            "tests_kept": self.tests_kept,
            "tests_new": self.tests_new,
            "pruned_subtrees": len(self.pruned),
            "pruned_leaves": self.pruned_leaves,
            "regrown_subtrees": len(self.regrown),
            "regrown_leaves": self.regrown_leaves,
        }


def _paths(tree: SaccadeTree) -> dict[int, tuple]:
    """Each node's path: the (test, value) pairs from the root down to it."""
    paths = {tree.root: ()}
    for node_id in tree.level_order():
        node = tree.nodes[node_id]
        for value, child in node.children.items():
            paths[child] = paths[node_id] + ((node.test, value),)
    return paths


def tree_changes(before: SaccadeTree, after: SaccadeTree) -> TreeChanges:
    """How ``after`` (a tree learned on from ``before``) differs from it: :class:`TreeChanges`.
    An old leaf whose path the new tree has, split further, is not pruned: it was grown on."""
    old_paths, new_paths = _paths(before), _paths(after)
    old = {path: before.nodes[node_id] for node_id, path in old_paths.items()}
    new = {path: after.nodes[node_id] for node_id, path in new_paths.items()}
    kept = {n for n in after.nodes if new_paths[n] in old and old[new_paths[n]].test == after.nodes[n].test}
    kept_paths = {new_paths[n] for n in kept}

    def below_kept(tree, node_id: int, paths: dict) -> bool:
        parent = tree.nodes[node_id].parent
        return parent is None or paths[parent] in kept_paths

    regrown = tuple(n for n in after.level_order() if n not in kept and below_kept(after, n, new_paths))
    pruned = tuple(
        n for n in before.level_order()
        if old_paths[n] not in kept_paths and below_kept(before, n, old_paths)
        and not (before.nodes[n].is_leaf and old_paths[n] in new)
    )

    def leaves(tree, roots) -> int:
        return sum(tree.nodes[n].is_leaf for root in roots for n in tree.subtree(root))

    def tests(tree) -> set:
        return {node.test for node in tree.nodes.values() if node.test is not None}

    return TreeChanges(
        new=frozenset(set(after.nodes) - kept),
        pruned=pruned,
        regrown=regrown,
        kept_leaves=sum(after.nodes[n].is_leaf for n in kept),
        pruned_leaves=leaves(before, pruned),
        regrown_leaves=leaves(after, regrown),
        tests_kept=len(tests(after) & tests(before)),
        tests_new=len(tests(after) - tests(before)),
    )
