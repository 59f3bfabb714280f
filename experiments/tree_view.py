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

So that a reader can picture what the tree looks at, not only read coordinates: a word's
edge carries a swatch of the word's mean colour (colour words; a grey one for words with
no colour, the SIFT codewords), an action is an arrow (:data:`ARROWS`), a word of a past
image is marked :data:`PAST`, a node grown since the model a run learned on from is
outlined in :data:`NEW_COLOUR` (the legend counts what was kept, pruned and grown), a leaf knows its share of all visits, and a test that reads
a FOA gets a :class:`Frame`: the first of some camera images (:func:`sightings`) whose
traversal reached it, with that FOA on it.
"""

from __future__ import annotations

import heapq
from collections import Counter
from dataclasses import dataclass

import cv2
import numpy as np

from learner.colour import ColourCodebook
from learner.history import NULL
from learner.tree import EqualsTest, PastSaccadeTest, saccade_of, tree_changes

ARROWS = {
    "forward": "↑",
    "up": "↑",
    "down": "↓",
    "left": "←",
    "right": "→",
    "turn-left": "↺",  # anticlockwise, seen from above
    "turn-right": "↻",
}
"""Action name -> the arrow a picture shows for it; other names (``class 3``) are shown as they are."""
PAST = "◷"
"""The mark of a word read in a past image (a clock face): a past saccade's edges."""
NEW_COLOUR = "#9467bd"
"""The (purple) outline of a node grown since the model a run learned on from (``NodeView.new``)."""
NO_COLOUR = "#d9d9d9"
"""The swatch of a word that has no colour (a SIFT codeword): grey, with its number."""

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


def arrow(action_name: str) -> str:
    """The arrow of an action (:data:`ARROWS`), else its name."""
    return ARROWS.get(action_name, action_name)


def edge_label(test, value: int, n_codewords: int, action_names) -> str:
    """The text of the edge taken when ``test`` reads ``value``."""
    fields = test.to_dict()
    kind = fields.get("kind")
    if value == NULL:
        return "NULL"  # before the episode's start (history, past saccades)
    if kind == "history" and fields["of"] == "action":
        return arrow(action_names[value]) if 0 <= value < len(action_names) else str(value)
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
        word = "EMPTY" if value == n_codewords else str(value)
        return PAST + word if kind == "past-saccade" else word
    return str(value)


def edge_word(test, value: int, n_codewords: int) -> int | None:
    """The word the edge taken when ``test`` reads ``value`` stands for, or None (EMPTY, NULL,
    not a word): a word test's value, or an equals test's word on its "yes" edge."""
    fields = test.to_dict()
    if fields.get("kind") == "equals":
        return fields["value"] if value == 1 and reads_a_word(fields["test"]) else None
    return value if reads_a_word(fields) and value not in (NULL, n_codewords) else None


def word_colours(codebook) -> list[str] | None:
    """Each word's mean colour as ``#rrggbb``: the L*a*b* of its k-means centre (colour words
    standardise their features, so the centre times the scale), or None for a codebook whose
    words have no colour (SIFT)."""
    if not isinstance(codebook, ColourCodebook) or codebook.centers_ is None:
        return None
    lab = np.clip(np.rint(codebook.centers_[:, :3] * codebook.scale_[:3]), 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(lab[None], cv2.COLOR_LAB2RGB)[0]
    return ["#{:02x}{:02x}{:02x}".format(*map(int, pixel)) for pixel in rgb]


def ink(swatch: str) -> str:
    """Black or white, whichever reads on a ``#rrggbb`` background (its luma)."""
    red, green, blue = (int(swatch[i : i + 2], 16) for i in (1, 3, 5))
    return "black" if 0.299 * red + 0.587 * green + 0.114 * blue > 128 else "white"


def percent(share: float) -> str:
    """A share as a whole percentage; one below 1 % as "<1%" rather than "0%"."""
    return f"{share:.0%}" if share >= 0.005 or share == 0 else "<1%"


@dataclass(frozen=True, eq=False)  # an image: compared by identity, not by its pixels
class Frame:
    """A camera image that reached a test node, with the FOA the test read in it: in that
    image (``lag`` 0) or, for a past saccade, in the image ``lag`` decisions earlier."""

    image: np.ndarray
    centre: tuple[int, int]
    radius: int
    lag: int = 0

    def thumbnail(self, width: int) -> np.ndarray:
        """The image shrunk to ``width`` pixels (area averaging), the FOA drawn on it as a
        yellow circle (cyan for a past image's) inside a black ring that reads on any scene."""
        height, full_width = self.image.shape[:2]
        scale = width / full_width
        small = cv2.resize(self.image, (width, max(1, round(height * scale))), interpolation=cv2.INTER_AREA)
        if small.ndim == 2:
            small = cv2.cvtColor(small, cv2.COLOR_GRAY2RGB)
        centre = (round(self.centre[0] * scale), round(self.centre[1] * scale))
        radius = max(2, round(self.radius * scale))
        cv2.circle(small, centre, radius, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.circle(small, centre, radius, (0, 255, 255) if self.lag else (255, 255, 0), 1, cv2.LINE_AA)
        return small


def sightings(agent, episodes):
    """``(images of the episode so far, traversal)`` for every image of ``episodes`` (each a
    list of an episode's camera images in order), decided greedily in order from a fresh
    history: as the agent acted on images it met itself, so history tests take the branches
    they took and a past saccade has its past image."""
    for episode in episodes:
        agent.begin_episode()
        for index, image in enumerate(episode):
            yield episode[: index + 1], agent.decide(image)[0]


def node_frames(tree, seen, radius: int) -> dict[int, Frame]:
    """Node id -> the :class:`Frame` of the first of ``seen`` (:func:`sightings`) whose traversal
    reached that node, for the tests that read a FOA; a past saccade needs its past image, so
    a traversal from an episode's first images gives it none."""
    frames: dict[int, Frame] = {}
    for images, traversal in seen:
        foas = iter(traversal.scanpath)  # the FOAs of the path's saccades, in order
        for node_id in traversal.nodes[:-1]:
            test = tree.nodes[node_id].test
            centre = next(foas) if saccade_of(test) is not None else None
            inner = test.test if isinstance(test, EqualsTest) else test
            if node_id in frames:
                continue
            if isinstance(inner, PastSaccadeTest) and len(images) > inner.lag:
                frames[node_id] = Frame(images[-1 - inner.lag], (inner.x, inner.y), radius, inner.lag)
            elif centre is not None:
                frames[node_id] = Frame(images[-1], centre, radius)
    return frames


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
    swatch: str | None  # the edge's word's colour (NO_COLOUR: a word without one); None: no word
    visits: int  # traversals of the edge into it counted while learning (the root: their sum)
    of_visits: float | None  # those visits over the root's; None when nothing was counted
    n_leaves: int
    action: str  # a leaf's greedy action; a subtree's: that of most of its leaves' visits
    arrow: str  # that action's arrow (or its name)
    share: float  # the fraction of the subtree's leaf visits (or leaves) with that action
    new: bool = False  # grown since the model learning went on from (TreeView's ``changes``)

    @property
    def is_leaf(self) -> bool:
        return not self.children


class TreeView:
    """The nodes of ``tree`` with their labels and counts (see the module doc).

    ``greedy(leaf_id) -> action index``; ``n_codewords`` names the word ``EMPTY``;
    ``colours`` (:func:`word_colours`) gives each word's swatch, else words are grey;
    ``frames`` (:func:`node_frames`) a camera frame for some test nodes; ``changes``
    (:func:`learner.tree.tree_changes` from the model a run learned on from) marks the
    nodes grown since (``NodeView.new``) and says in the legend what was pruned.
    """

    def __init__(self, tree, greedy, n_codewords: int, action_names, colours=None, frames=None,
                 changes=None):
        self.tree = tree
        self.changes = changes
        self.root = tree.root
        self.n_leaves = tree.n_leaves
        self.average_depth = tree.average_depth()
        self.frames: dict[int, Frame] = dict(frames or {})
        self.arrows = {name: ARROWS[name] for name in action_names if name in ARROWS}
        order = tree.level_order()
        self.rank = {node_id: index for index, node_id in enumerate(order)}
        visits = {tree.root: sum(tree.nodes[tree.root].visits.values())}
        edges, swatches = {tree.root: ""}, {tree.root: None}
        for node_id in order:
            node = tree.nodes[node_id]
            for value, child in node.children.items():
                visits[child] = node.visits.get(value, 0)
                edges[child] = edge_label(node.test, value, n_codewords, action_names)
                word = edge_word(node.test, value, n_codewords)
                swatches[child] = None if word is None else colours[word] if colours else NO_COLOUR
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
                swatch=swatches[node_id],
                visits=int(visits[node_id]),
                of_visits=visits[node_id] / visits[tree.root] if visits[tree.root] else None,
                n_leaves=sum(by_leaves[node_id].values()),
                action=str(action_names[action]),
                arrow=arrow(str(action_names[action])),
                share=counts[action] / sum(counts.values()),
                new=changes is not None and node_id in changes.new,
            )

    @classmethod
    def of_agent(cls, agent, episodes=(), before=None) -> TreeView:
        """The view of a fitted agent's tree, its frames from the camera images of
        ``episodes`` (:func:`sightings`; none: no frames), its changes from the tree
        ``before`` (the model it learned on from), if given."""
        seen = sightings(agent, episodes)
        return cls(
            agent.tree_, agent.q_table_.greedy, agent.codebook_.n_codewords, agent.action_names_,
            colours=word_colours(agent.codebook_),
            frames=node_frames(agent.tree_, seen, agent.config.radius),
            changes=None if before is None else tree_changes(before, agent.tree_),
        )

    def legend(self) -> str:
        """What the marks mean, as one line: the arrows of the actions, :data:`PAST` and,
        for a tree learned on from another, what it kept, pruned and grew."""
        marks = [f"{mark} {name}" for name, mark in self.arrows.items()]
        if any(node.kind == "past-saccade" for node in self.nodes.values()):
            marks.append(f"{PAST} a word read in a past image")
        if self.changes is not None:
            c = self.changes
            marks.append(
                f"purple outline: grown since the model it learned on from ({c.kept_leaves} leaves kept; "
                f"{len(c.pruned)} subtrees of {c.pruned_leaves} leaves pruned, "
                f"{len(c.regrown)} of {c.regrown_leaves} grown; {c.tests_kept} of its tests asked "
                f"before, {c.tests_new} new)"
            )
        return "   ".join(marks)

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
