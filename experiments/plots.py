"""Pictures of a run: the learned tree (like the paper's Fig. 1; folded where it is large,
with the whole tree as ``tree.html``) and learning curves."""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.offsetbox import AnnotationBbox, OffsetImage

from experiments.tree_page import write_tree_page
from experiments.tree_view import NEW_COLOUR, TreeView, ink, percent

DPI = 110
MAX_PIXELS = 4000
"""The long side of ``tree.png`` at most, in pixels at :data:`DPI` (a screen and Pillow open it)."""
MAX_BOXES = 36
"""The bottom row of ``tree.png`` at most (leaves and folded subtrees): wider trees fold."""
_MAX_INCHES = MAX_PIXELS / DPI
_LEVEL_INCHES, _MARGIN_INCHES, _BOX_INCHES = 1.6, 2.5, 0.9
MAX_LEVELS = int((_MAX_INCHES - _MARGIN_INCHES - 0.5) // _LEVEL_INCHES)
"""The levels below the root ``tree.png`` shows at most: deeper subtrees fold."""
FRAME_INCHES = 0.8
"""The width of a test node's camera frame on ``tree.png`` (less where the boxes are closer)."""


def picture_opened(view: TreeView, max_boxes: int = MAX_BOXES, max_depth: int | None = None) -> set[int]:
    """The internal nodes ``tree.png`` opens (and ``tree.html`` opens first)."""
    return view.expanded(max_boxes, MAX_LEVELS if max_depth is None else min(max_depth, MAX_LEVELS))


def camera_episodes(agent, env, seeds=range(7, 19), steps: int = 10) -> list[list]:
    """The camera images of the agent's greedy episodes from ``env.reset(seed=s)``, at most
    ``steps`` each: images such as it meets, to show on the tree's test nodes
    (:func:`draw_tree_pictures`). The first seeds are the starts of train_epuck.py's
    ``scanpaths.png``; 12 of 10 steps render in about a second on the e-puck."""
    episodes = []
    for seed in seeds:
        observation, _ = env.reset(seed=int(seed))
        agent.begin_episode()
        images = []
        for _ in range(steps):
            images.append(observation[agent.config.observation_key] if isinstance(observation, dict)
                          else observation)
            observation, _, terminated, truncated, _ = env.step(agent.act(observation))
            if terminated or truncated:
                break
        episodes.append(images)
    return episodes


def draw_tree_pictures(
    agent,
    folder: Path,
    leaf_labels: dict[int, str] | None = None,
    max_boxes: int = MAX_BOXES,
    max_depth: int | None = None,
    episodes=(),
    before=None,
) -> tuple[Path, Path]:
    """A run's ``tree.png`` (:func:`draw_tree`) and ``tree.html``, the whole tree to explore
    (:mod:`experiments.tree_page`), opening first what the picture shows. ``episodes``
    (lists of camera images, e.g. :func:`camera_episodes`) give the test nodes they reach
    their frames; ``before``, the tree of the model the run learned on from, marks what
    grew since (:meth:`TreeView.of_agent`)."""
    view = TreeView.of_agent(agent, episodes, before)
    png = draw_tree(agent, Path(folder) / "tree.png", leaf_labels, max_boxes=max_boxes,
                    max_depth=max_depth, view=view)
    page = write_tree_page(view, Path(folder) / "tree.html", picture_opened(view, max_boxes, max_depth),
                           leaf_labels=leaf_labels)
    return png, page


def _layout(view: TreeView, opened: set[int]) -> dict[int, tuple[float, float]]:
    """x: the bottom row's boxes side by side, a parent above the middle of its children; y: -depth."""
    positions, next_x = {}, [0]
    stack = [(view.root, False)]
    while stack:  # depth first, children in value order; a parent placed after its children
        node_id, children_done = stack.pop()
        node = view.nodes[node_id]
        if node_id not in opened:
            positions[node_id] = (next_x[0], -node.depth)
            next_x[0] += 1
        elif children_done:
            xs = [positions[child][0] for child in node.children]
            positions[node_id] = (sum(xs) / len(xs), -node.depth)
        else:
            stack.append((node_id, True))
            stack.extend((child, False) for child in reversed(node.children))
    return positions


def draw_tree(
    agent,
    path: Path,
    leaf_labels: dict[int, str] | None = None,
    title: str = "",
    max_boxes: int = MAX_BOXES,
    max_depth: int | None = None,
    view: TreeView | None = None,
) -> Path:
    """Draw ``agent.tree_`` (or ``view``) to ``path``: :func:`tree_figure`, at :data:`DPI`."""
    view = view or TreeView.of_agent(agent)
    figure = tree_figure(view, picture_opened(view, max_boxes, max_depth), leaf_labels, title)
    figure.savefig(path, dpi=DPI)
    plt.close(figure)
    return path


def tree_figure(
    view: TreeView, opened: set[int], leaf_labels: dict[int, str] | None = None, title: str = ""
):
    """The tree's picture: tests in internal nodes, values on edges, greedy actions at
    leaves, as the paper's Fig. 1.

    Only the ``opened`` nodes (:func:`picture_opened`) show their children; every other
    subtree is one grey box: its test, leaves, visits and best action. So a tree of more
    than :data:`MAX_BOXES` leaves or :data:`MAX_LEVELS` levels shows its most visited
    nodes and stays at most :data:`MAX_PIXELS` on its long side. ``leaf_labels`` (leaf id
    -> text) shows, e.g., the grid cells classified under each leaf.

    What each shows (experiments/tree_view.py): a test with a frame is that camera image
    with its FOA circled, its test's text below; an edge of a word is a swatch of the
    word's colour with its number; a leaf is its action's arrow with its share of the
    visits (and its id, small, beside it).
    """
    shown = view.shown(opened)
    positions = _layout(view, opened)
    n_boxes = sum(1 for node_id in shown if node_id not in opened)
    n_folded = sum(1 for node_id in shown if node_id not in opened and not view.nodes[node_id].is_leaf)
    spacing = min(_BOX_INCHES, (_MAX_INCHES - 2) / n_boxes)
    frame_pixels = round(min(FRAME_INCHES, 0.9 * spacing) * DPI)
    depth = max(-y for _, y in positions.values())
    figure, axes = plt.subplots(
        figsize=(max(6.0, spacing * n_boxes + 2), _LEVEL_INCHES * depth + _MARGIN_INCHES)
    )
    for node_id in shown:
        node = view.nodes[node_id]
        x, y = positions[node_id]
        if node_id in opened:
            for child in node.children:
                cx, cy = positions[child]
                axes.plot([x, cx], [y, cy], color="0.6", lw=1, zorder=1)
                _edge_label(axes, ((x + cx) / 2, (y + cy) / 2), view.nodes[child])
        if node.is_leaf:
            _leaf(axes, (x, y), node, leaf_labels)
            continue
        colour = "tab:blue" if node.kind == "history" else "tab:green"
        below = 0.0  # points from the node's centre down to where its text starts
        if node_id in view.frames:
            below = _frame(axes, (x, y), view.frames[node_id].thumbnail(frame_pixels),
                           NEW_COLOUR if node.new else colour)
        elif node_id in opened:
            axes.scatter([x], [y], s=900, color=colour, alpha=0.3, zorder=2,
                         edgecolors=NEW_COLOUR if node.new else "none", linewidths=2.5)
        if node_id in opened:
            text = node.label.replace("\n", " ") if below else node.label
            axes.annotate(text, (x, y), xytext=(0, -below), textcoords="offset points", ha="center",
                          va="top" if below else "center", fontsize=6, zorder=4,
                          bbox={"fc": "white", "ec": "none", "pad": 0.3, "alpha": 0.8} if below else None)
        else:
            axes.annotate(
                f"{node.label}\n{node.n_leaves} leaves\n{node.visits} visits\n"
                f"best {node.arrow} {percent(node.share)}",
                (x, y), xytext=(0, -below), textcoords="offset points", ha="center", va="top",
                fontsize=6, zorder=3, bbox={"boxstyle": "round", "fc": "0.92",
                                            "ec": NEW_COLOUR if node.new else "0.5"},
            )
    heading = title or f"{view.n_leaves} states, average depth {view.average_depth:.2f}"
    if n_folded:
        heading += f"\n{n_folded} subtrees folded into grey boxes (their leaves, visits and best action)"
    legend = view.legend()
    if legend:  # wrapped to the picture's width (about 9 characters an inch at its size)
        heading += "\n" + textwrap.fill(legend, max(60, int(9 * figure.get_figwidth())))
    axes.set_title(heading)
    axes.axis("off")
    axes.set_ylim(-depth - 1.2, 0.6)
    figure.tight_layout()
    return figure


def _edge_label(axes, at, child) -> None:
    """The value on the edge into ``child``: a swatch of its word's colour, else plain text
    (an action's arrow, one character, larger)."""
    fill = child.swatch or "white"
    glyph = len(child.edge) == 1 and not child.swatch
    axes.text(*at, child.edge, color=ink(fill) if child.swatch else "tab:blue", fontsize=10 if glyph else 7,
              ha="center", va="center", zorder=3,
              bbox={"fc": fill, "ec": "0.4" if child.swatch else "none", "pad": 1.2 if child.swatch else 0.5})


def _leaf(axes, at, node, leaf_labels) -> None:
    """A leaf: its action's arrow in the orange disc, its id beside it, its share of the
    visits (and its ``leaf_labels`` text) below."""
    x, y = at
    axes.scatter([x], [y], s=500, color="tab:orange", zorder=2,
                 edgecolors=NEW_COLOUR if node.new else "none", linewidths=2.5)
    large = len(node.arrow) == 1  # an arrow, else a name (``class 3``) that must fit the disc
    axes.text(x, y, node.arrow, ha="center", va="center", fontsize=12 if large else 6, zorder=3)
    axes.annotate(f"{node.id}", at, xytext=(9, 9), textcoords="offset points", fontsize=5,
                  color="0.4", ha="left", va="bottom")
    below = [] if node.of_visits is None else [f"{percent(node.of_visits)} of visits"]
    if leaf_labels:
        below.append(leaf_labels.get(node.id, ""))
    if below:
        axes.text(x, y - 0.32, "\n".join(below), ha="center", va="top", fontsize=7)


def _frame(axes, at, thumbnail, colour) -> float:
    """Draw ``thumbnail`` (pixels at :data:`DPI`) centred on ``at`` with a ``colour`` border;
    returns its half height in points, where the node's text goes below it."""
    image = OffsetImage(thumbnail, zoom=72 / DPI)  # one thumbnail pixel a pixel of tree.png
    axes.add_artist(AnnotationBbox(image, at, frameon=True, pad=0.1, zorder=2,
                                   bboxprops={"edgecolor": colour, "linewidth": 1.5}))
    return thumbnail.shape[0] * 72 / DPI / 2 + 2


def plot_learning_curve(
    curve: list[dict], path: Path, reference: float | None = None, title: str = ""
) -> Path:
    """Mean return per phase (policy and tree-update phases apart) and the number of states;
    with the greedy success measured after policy phases (``learn(evaluate=...)``) a third panel."""
    evaluated = [r for r in curve if r.get("greedy_success") is not None]
    figure, panels = plt.subplots(3 if evaluated else 2, 1, figsize=(7, 7 if evaluated else 5), sharex=True)
    top, bottom = panels[0], panels[-1]
    if evaluated:
        panels[1].plot(
            [r["phase"] for r in evaluated], [r["greedy_success"] for r in evaluated], "o-", ms=4,
            color="tab:green",
        )
        panels[1].set_ylabel("greedy success\n(validation starts)")
        panels[1].set_ylim(-0.05, 1.05)
    for kind, marker in (("policy", "o-"), ("tree-update", "s--")):
        records = [r for r in curve if r["kind"] == kind]
        top.plot(
            [r["phase"] for r in records],
            [r["mean_return"] for r in records],
            marker,
            label=f"{kind} phases",
            ms=4,
        )
    if reference is not None:
        top.axhline(reference, color="tab:red", lw=1, label="reference")
    top.set_ylabel("mean return")
    top.legend(fontsize=8)
    bottom.plot([r["phase"] for r in curve], [r["n_states"] for r in curve], "k.-")
    bottom.set_ylabel("states (leaves)")
    bottom.set_xlabel("phase")
    top.set_title(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
