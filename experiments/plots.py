"""Pictures of a run: the learned tree (like the paper's Fig. 1) and learning curves."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from learner.history import NULL
from learner.tree import (
    SACCADE_TESTS,
    AnchoredSaccadeTest,
    HistoryTest,
    PresenceTest,
    SaccadeTest,
    SensorTest,
)


def _test_label(test) -> str:
    if isinstance(test, SaccadeTest):
        return f"FOA\n({test.x},{test.y})"
    if isinstance(test, AnchoredSaccadeTest):
        # No fixed pixels: the FOA is this offset from each image's anchor (learner/anchor.py).
        offset = f"({test.dx},{test.dy})"
        return f"FOA\nanchor+{'sR' if test.similarity else ''}{offset}"
    if isinstance(test, HistoryTest):
        return f"{'a' if test.of == 'action' else 's'}[t-{test.lag}]"
    if isinstance(test, PresenceTest):
        return f"word {test.word}\nanywhere?"
    if isinstance(test, SensorTest):
        return f"sensor {test.index}\n{'/'.join(map(str, test.bins_mm))} mm"
    return str(test)


def _edge_label(test, value, n_codewords, action_names) -> str:
    if value == NULL and isinstance(test, HistoryTest):
        return "NULL"
    if isinstance(test, SACCADE_TESTS):
        return "EMPTY" if value == n_codewords else str(value)
    if isinstance(test, HistoryTest) and test.of == "action":
        return action_names[value] if 0 <= value < len(action_names) else str(value)
    if isinstance(test, HistoryTest):
        return f"in {value}"
    if isinstance(test, PresenceTest):
        return "yes" if value else "no"
    return str(value)


def draw_tree(
    agent, path: Path, leaf_labels: dict[int, str] | None = None, title: str = ""
) -> Path:
    """Draw ``agent.tree_``: tests in internal nodes, values on edges, greedy actions at leaves.

    ``leaf_labels`` (leaf id -> text) shows, e.g., the grid cells classified under each leaf.
    """
    tree, q_table = agent.tree_, agent.q_table_
    n_codewords = agent.codebook_.n_codewords
    names = agent.action_names_
    positions, next_x = {}, [0]

    def place(node_id):
        node = tree.nodes[node_id]
        if node.is_leaf:
            positions[node_id] = (next_x[0], -node.depth)
            next_x[0] += 1
            return
        for value in sorted(node.children):
            place(node.children[value])
        xs = [positions[node.children[v]][0] for v in node.children]
        positions[node_id] = (sum(xs) / len(xs), -node.depth)

    place(tree.root)
    width = max(6.0, 0.9 * tree.n_leaves + 2)
    depth = max(-y for _, y in positions.values())
    figure, axes = plt.subplots(figsize=(width, 1.6 * depth + 2.5))
    for node in tree.nodes.values():
        x, y = positions[node.id]
        for value, child in node.children.items():
            cx, cy = positions[child]
            axes.plot([x, cx], [y, cy], color="0.6", lw=1, zorder=1)
            label = _edge_label(node.test, value, n_codewords, names)
            axes.text(
                (x + cx) / 2,
                (y + cy) / 2,
                label,
                color="tab:blue",
                fontsize=7,
                ha="center",
                va="center",
                bbox={"fc": "white", "ec": "none", "pad": 0.5},
            )
        if node.is_leaf:
            action = names[q_table.greedy(node.id)]
            axes.scatter([x], [y], s=500, color="tab:orange", zorder=2)
            axes.text(x, y, f"{node.id}", ha="center", va="center", fontsize=7, zorder=3)
            below = action if not leaf_labels else f"{action}\n{leaf_labels.get(node.id, '')}"
            axes.text(x, y - 0.32, below, ha="center", va="top", fontsize=7)
        else:
            colour = "tab:blue" if isinstance(node.test, HistoryTest) else "tab:green"
            axes.scatter([x], [y], s=900, color=colour, alpha=0.3, zorder=2)
            axes.text(x, y, _test_label(node.test), ha="center", va="center", fontsize=6, zorder=3)
    axes.set_title(title or f"{tree.n_leaves} states, average depth {tree.average_depth():.2f}")
    axes.axis("off")
    axes.set_ylim(-depth - 1.2, 0.6)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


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
