"""Post-pruning (end of Table I, section II.B; docs/algorithm.md, 'Pruning').

Two rules, applied bottom-up:

1. **Unreached leaves** (``visits`` given): a leaf that no image reached during
   the last learning run is removed with its edge; after a perturbation
   (section III.D) this is what drops the leaf that only the old image reached.
   The root and the last child of a node are kept. An image that would have
   reached such a leaf goes to the most-visited sibling instead, so its greedy
   action may change: the rule keeps every action only where ``visits`` count
   everything the agent meets (the incremental tree's whole learn() call; not a
   tree refitted every phase, whose counts span one phase:
   :meth:`learner.agent.SaccadeTreeAgent.post_prune`).
2. **Same greedy action**: an internal node whose leaves all have the same
   greedy action collapses into one leaf whose Q row is the visit-weighted mean
   of theirs. A weighted mean of rows that share their (first) argmax keeps it,
   so no greedy action of any image changes.

A subtree holding a node that a state-history test uses as a child key is not
collapsed, so those tests keep their meaning.
"""

from __future__ import annotations

import numpy as np

from learner.qtable import QTable
from learner.tree import SaccadeTree


def prune(tree: SaccadeTree, q_table: QTable, visits: dict[int, int] | None = None) -> int:
    """Prune ``tree`` in place (and ``q_table`` with it); return the number of leaves removed."""
    before = tree.n_leaves
    if visits is not None:
        _drop_unreached(tree, q_table, visits)
    _collapse_agreeing(tree, q_table, visits or {})
    return before - tree.n_leaves


def _post_order(tree: SaccadeTree) -> list[int]:
    return tree.level_order()[::-1]


def _drop_unreached(tree: SaccadeTree, q_table: QTable, visits: dict[int, int]) -> None:
    for node_id in _post_order(tree):
        node = tree.nodes.get(node_id)
        if node is None or node.is_leaf:
            continue
        referenced = tree.referenced_by_state_tests()
        for value, child in list(node.children.items()):
            if len(node.children) == 1:
                break
            child_node = tree.nodes[child]
            if child_node.is_leaf and visits.get(child, 0) == 0 and child not in referenced:
                tree.remove_child(node_id, value)
                q_table.rows.pop(child, None)


def _collapse_agreeing(tree: SaccadeTree, q_table: QTable, visits: dict[int, int]) -> None:
    for node_id in _post_order(tree):
        node = tree.nodes.get(node_id)
        if node is None or node.is_leaf:
            continue
        subtree = tree.subtree(node_id)
        leaves = [n for n in subtree if tree.nodes[n].is_leaf]
        if len({q_table.greedy(leaf) for leaf in leaves}) != 1:
            continue
        if set(subtree[1:]) & tree.referenced_by_state_tests():
            continue
        counts = [visits.get(leaf, 0) for leaf in leaves]
        weights = np.array(counts, dtype=np.float64) if sum(counts) else np.ones(len(leaves))
        merged = weights @ np.array([q_table.row(leaf) for leaf in leaves]) / weights.sum()
        if int(np.argmax(merged)) != q_table.greedy(leaves[0]):
            continue  # floating-point rounding made a tie: keep the subtree
        for leaf in leaves:
            q_table.rows.pop(leaf, None)
        tree.collapse(node_id)
        q_table.rows[node_id] = merged
        visits[node_id] = sum(counts)
