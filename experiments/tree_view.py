"""What a picture of the learned tree shows, for ``tree.png`` (experiments/plots.py) and
the explorable ``tree.html`` (experiments/tree_page.py).

For every node: the text of its test (or its leaf), the value on the edge into it, its
visits, the leaves under it and their best action. :meth:`TreeView.expanded` picks the
internal nodes a picture opens within a budget of boxes and levels; every other subtree
is drawn as one box (its test, leaves, visits and best action), so a 1000-leaf tree
still gives a picture a screen shows, while a small tree (the gridworld's, the paper's
Fig. 1) is drawn whole.

Labels dispatch on ``test.to_dict()["kind"]``: a kind without an entry in
:data:`TEST_LABELS` is shown as its kind and its fields, and any test naming a FOA
(``x, y`` or ``dx, dy``) reads a word, so its edges show words and ``EMPTY``.
"""

from __future__ import annotations

import heapq
from collections import Counter
from dataclasses import dataclass

from learner.history import NULL

TEST_LABELS = {
    "saccade": lambda t: f"FOA\n({t['x']},{t['y']})",
    # No fixed pixels: the FOA is this offset from each image's anchor (learner/anchor.py).
    "anchored": lambda t: f"FOA\nanchor+{'sR' if t['similarity'] else ''}({t['dx']},{t['dy']})",
    "history": lambda t: f"{'a' if t['of'] == 'action' else 's'}[t-{t['lag']}]",
    "past-saccade": lambda t: f"FOA ({t['x']},{t['y']})\nat t-{t['lag']}",
    "presence": lambda t: f"word {t['word']}\nanywhere?",
    "sensor": lambda t: f"sensor {t['index']}\n{'/'.join(map(str, t['bins_mm']))} mm",
    # A binary split: the wrapped test's text, asking for one value (edges yes / no).
    "equals": lambda t: f"{label_of(t['test'])}\n= {t['value']}?",
}
"""Test kind -> its node text, from the test's ``to_dict()``."""


def node_label(test) -> str:
    """The text of a test's node: from :data:`TEST_LABELS`, else its kind and fields."""
    fields = test.to_dict()
    return label_of({"kind": type(test).__name__, **fields})


def label_of(fields: dict) -> str:
    """The text of a test given as its ``to_dict()``."""
    kind = fields["kind"]
    if kind in TEST_LABELS:
        return TEST_LABELS[kind](fields)
    return f"{kind}\n" + " ".join(f"{key}={value}" for key, value in fields.items() if key != "kind")


def reads_a_word(fields: dict) -> bool:
    """Whether a test (its ``to_dict()``) reads the word at a FOA: it names one."""
    return {"x", "y"} <= fields.keys() or {"dx", "dy"} <= fields.keys()


def edge_label(test, value: int, n_codewords: int, action_names) -> str:
    """The text of the edge taken when ``test`` reads ``value``."""
    fields = test.to_dict()
    kind = fields.get("kind")
    if value == NULL:
        return "NULL"  # before the episode's start (history, past saccades)
    if kind == "history" and fields["of"] == "action":
        return action_names[value] if 0 <= value < len(action_names) else str(value)
    if kind == "history":
        return f"in {value}"  # the state lies in this child's subtree
    if kind in ("presence", "equals"):
        return "yes" if value else "no"
    if kind == "sensor":
        bins = fields["bins_mm"]
        if value == 0:
            return f"<{bins[0]}"
        return f">={bins[-1]}" if value >= len(bins) else f"{bins[value - 1]}-{bins[value]}"
    if reads_a_word(fields):
        return "EMPTY" if value == n_codewords else str(value)
    return str(value)


@dataclass(frozen=True)
class NodeView:
    """One node as the pictures show it."""

    id: int
    parent: int | None
    depth: int
    children: tuple[int, ...]  # in the order of their values
    label: str  # the test's text; "" for a leaf
    kind: str  # the test's kind, or "leaf"
    edge: str  # the value on the edge from the parent; "" for the root
    visits: int  # traversals of the edge into it counted while learning (the root: their sum)
    n_leaves: int
    action: str  # a leaf's greedy action; a subtree's: that of most of its leaves' visits
    share: float  # the fraction of the subtree's leaf visits (or leaves) with that action

    @property
    def is_leaf(self) -> bool:
        return not self.children


class TreeView:
    """The nodes of ``tree`` with their labels and counts (see the module doc).

    ``greedy(leaf_id) -> action index``; ``n_codewords`` names the word ``EMPTY``.
    """

    def __init__(self, tree, greedy, n_codewords: int, action_names):
        self.tree = tree
        self.root = tree.root
        self.n_leaves = tree.n_leaves
        self.average_depth = tree.average_depth()
        order = tree.level_order()
        self.rank = {node_id: index for index, node_id in enumerate(order)}
        visits = {tree.root: sum(tree.nodes[tree.root].visits.values())}
        edges = {tree.root: ""}
        for node_id in order:
            node = tree.nodes[node_id]
            for value, child in node.children.items():
                visits[child] = node.visits.get(value, 0)
                edges[child] = edge_label(node.test, value, n_codewords, action_names)
        # Bottom-up (reversed level order): the visits and leaves of each action under a node.
        by_visits: dict[int, Counter] = {}
        by_leaves: dict[int, Counter] = {}
        for node_id in reversed(order):
            node = tree.nodes[node_id]
            if node.is_leaf:
                action = greedy(node_id)
                by_visits[node_id] = Counter({action: visits[node_id]})
                by_leaves[node_id] = Counter({action: 1})
            else:
                by_visits[node_id] = sum((by_visits[c] for c in node.children.values()), Counter())
                by_leaves[node_id] = sum((by_leaves[c] for c in node.children.values()), Counter())
        self.nodes: dict[int, NodeView] = {}
        for node_id in order:
            node = tree.nodes[node_id]
            counts = by_visits[node_id] if sum(by_visits[node_id].values()) else by_leaves[node_id]
            # The most common action; the lowest index among ties (as QTable.greedy).
            action = min(counts, key=lambda a: (-counts[a], a))
            self.nodes[node_id] = NodeView(
                id=node_id,
                parent=node.parent,
                depth=node.depth,
                children=tuple(node.children[v] for v in sorted(node.children)),
                label="" if node.is_leaf else node_label(node.test),
                kind="leaf" if node.is_leaf else node.test.to_dict().get("kind", "?"),
                edge=edges[node_id],
                visits=int(visits[node_id]),
                n_leaves=sum(by_leaves[node_id].values()),
                action=str(action_names[action]),
                share=counts[action] / sum(counts.values()),
            )

    @classmethod
    def of_agent(cls, agent) -> TreeView:
        return cls(
            agent.tree_, agent.q_table_.greedy, agent.codebook_.n_codewords, agent.action_names_
        )

    def expanded(self, max_boxes: int, max_depth: int | None = None) -> set[int]:
        """The internal nodes a picture opens; every other internal node shown is a folded box.

        Nodes open most-visited first (level order among ties, so a parent before its
        children) while the boxes in the bottom row of the picture (its leaves and
        folded subtrees) stay at most ``max_boxes``, and only nodes above depth
        ``max_depth`` open. A tree of at most ``max_boxes`` leaves and depth
        ``max_depth`` opens whole.
        """
        if max_boxes < 1:
            raise ValueError(f"a tree picture needs at least 1 box, got max_boxes={max_boxes}")
        opened, boxes = set(), 1
        waiting = [(-self.nodes[self.root].visits, self.rank[self.root], self.root)]
        while waiting:
            _, _, node_id = heapq.heappop(waiting)
            node = self.nodes[node_id]
            if node.is_leaf or (max_depth is not None and node.depth >= max_depth):
                continue
            if boxes + len(node.children) - 1 > max_boxes:
                continue  # too wide here; a narrower node may still open
            opened.add(node_id)
            boxes += len(node.children) - 1
            for child in node.children:
                heapq.heappush(waiting, (-self.nodes[child].visits, self.rank[child], child))
        return opened

    def shown(self, opened: set[int]) -> list[int]:
        """The nodes a picture with ``opened`` nodes draws, in level order."""
        return [
            node_id
            for node_id in sorted(self.nodes, key=self.rank.get)
            if self.nodes[node_id].parent is None or self.nodes[node_id].parent in opened
        ]
