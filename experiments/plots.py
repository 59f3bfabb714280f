"""Pictures of a run: the learned tree (like the paper's Fig. 1; folded where it is large,
with the whole tree as ``tree.html``) and learning curves."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from experiments.tree_page import write_tree_page
from experiments.tree_view import TreeView

DPI = 110
MAX_PIXELS = 4000
"""The long side of ``tree.png`` at most, in pixels at :data:`DPI` (a screen and Pillow open it)."""
MAX_BOXES = 36
"""The bottom row of ``tree.png`` at most (leaves and folded subtrees): wider trees fold."""
_MAX_INCHES = MAX_PIXELS / DPI
_LEVEL_INCHES, _MARGIN_INCHES, _BOX_INCHES = 1.6, 2.5, 0.9
MAX_LEVELS = int((_MAX_INCHES - _MARGIN_INCHES - 0.5) // _LEVEL_INCHES)
"""The levels below the root ``tree.png`` shows at most: deeper subtrees fold."""


def picture_opened(view: TreeView, max_boxes: int = MAX_BOXES, max_depth: int | None = None) -> set[int]:
    """The internal nodes ``tree.png`` opens (and ``tree.html`` opens first)."""
    return view.expanded(max_boxes, MAX_LEVELS if max_depth is None else min(max_depth, MAX_LEVELS))


def draw_tree_pictures(
    agent,
    folder: Path,
    leaf_labels: dict[int, str] | None = None,
    max_boxes: int = MAX_BOXES,
    max_depth: int | None = None,
) -> tuple[Path, Path]:
    """A run's ``tree.png`` (:func:`draw_tree`) and ``tree.html``, the whole tree to explore
    (:mod:`experiments.tree_page`), opening first what the picture shows."""
    view = TreeView.of_agent(agent)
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
    """
    shown = view.shown(opened)
    positions = _layout(view, opened)
    n_boxes = sum(1 for node_id in shown if node_id not in opened)
    n_folded = sum(1 for node_id in shown if node_id not in opened and not view.nodes[node_id].is_leaf)
    spacing = min(_BOX_INCHES, (_MAX_INCHES - 2) / n_boxes)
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
                axes.text(
                    (x + cx) / 2,
                    (y + cy) / 2,
                    view.nodes[child].edge,
                    color="tab:blue",
                    fontsize=7,
                    ha="center",
                    va="center",
                    bbox={"fc": "white", "ec": "none", "pad": 0.5},
                )
        if node.is_leaf:
            axes.scatter([x], [y], s=500, color="tab:orange", zorder=2)
            axes.text(x, y, f"{node.id}", ha="center", va="center", fontsize=7, zorder=3)
            below = node.action if not leaf_labels else f"{node.action}\n{leaf_labels.get(node.id, '')}"
            axes.text(x, y - 0.32, below, ha="center", va="top", fontsize=7)
        elif node_id in opened:
            colour = "tab:blue" if node.kind == "history" else "tab:green"
            axes.scatter([x], [y], s=900, color=colour, alpha=0.3, zorder=2)
            axes.text(x, y, node.label, ha="center", va="center", fontsize=6, zorder=3)
        else:
            axes.text(
                x,
                y,
                f"{node.label}\n{node.n_leaves} leaves\n{node.visits} visits\n"
                f"best {node.action} {node.share:.0%}",
                ha="center",
                va="top",
                fontsize=6,
                zorder=3,
                bbox={"boxstyle": "round", "fc": "0.92", "ec": "0.5"},
            )
    heading = title or f"{view.n_leaves} states, average depth {view.average_depth:.2f}"
    if n_folded:
        heading += f"\n{n_folded} subtrees folded into grey boxes (their leaves, visits and best action)"
    axes.set_title(heading)
    axes.axis("off")
    axes.set_ylim(-depth - 1.2, 0.6)
    figure.tight_layout()
    return figure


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
