"""The tree: traversal, scanpaths, history tests, the unseen-value rule, numbering, pruning."""

import itertools
from collections import Counter

import numpy as np
import pytest

from learner.history import NULL, History
from learner.pruning import prune
from learner.qtable import QTable
from learner.tree import HistoryTest, SaccadeTest, SaccadeTree


class FakePercept:
    """Answers tests from a dict of words and a History (the tree only calls ``read``)."""

    def __init__(self, words, history=None):
        self.words, self.history = words, history or History(2)

    def word(self, x, y):
        return self.words.get((x, y), 99)


def two_level_tree():
    tree = SaccadeTree()
    a, b = tree.split(0, SaccadeTest(10, 10), {0: 5, 1: 2})
    c, d = tree.split(a, SaccadeTest(20, 20), {3: 1, 4: 1})
    return tree, (a, b, c, d)


def test_traversal_gives_leaf_and_scanpath():
    tree, (a, b, c, d) = two_level_tree()
    visit = tree.traverse(FakePercept({(10, 10): 0, (20, 20): 4}))
    assert visit.leaf == d
    assert visit.scanpath == ((10, 10), (20, 20)) and visit.words == (0, 4)
    assert tree.traverse(FakePercept({(10, 10): 1})).scanpath == ((10, 10),)


def test_unseen_value_goes_to_most_visited_child():
    tree, (a, b, c, d) = two_level_tree()
    assert tree.traverse(FakePercept({(10, 10): 7})).leaf == tree.traverse(FakePercept({(10, 10): 0})).leaf
    for _ in range(10):  # counting visits can change which child is most visited
        tree.traverse(FakePercept({(10, 10): 1}), count=True)
    assert tree.traverse(FakePercept({(10, 10): 7})).leaf == b


def test_level_order_numbering_and_depth():
    tree, (a, b, c, d) = two_level_tree()
    assert tree.leaves() == [b, c, d]
    assert tree.leaf_numbers() == {b: 1, c: 2, d: 3}
    assert tree.average_depth() == pytest.approx((1 + 2 + 2) / 3)


def test_state_history_test_keeps_its_meaning_when_the_tree_grows():
    tree = SaccadeTree()
    left, right = tree.split(0, SaccadeTest(5, 5), {0: 1, 1: 1})
    # right: was the previous state inside `left`'s subtree, or inside `right`'s?
    after_left, after_right = tree.split(right, HistoryTest(1, "state"), {left: 3, right: 3})
    history = History(1)
    history.push(action=2, state=left)
    assert tree.traverse(FakePercept({(5, 5): 1}, history)).leaf == after_left
    # `left` is split later: a state recorded in one of its new leaves still reads "inside left"
    new_leaf, _ = tree.split(left, SaccadeTest(9, 9), {0: 1, 1: 1})
    history.push(action=2, state=new_leaf)
    assert tree.traverse(FakePercept({(5, 5): 1}, history)).leaf == after_left
    history.reset()  # NULL before the episode start: unseen here, so the most visited child
    assert HistoryTest(1, "state").read(FakePercept({}, history)) == NULL


def test_round_trip_through_dict_is_exact():
    tree, _ = two_level_tree()
    tree.nodes[3].candidates = (SaccadeTest(1, 2), HistoryTest(1, "action"))
    again = SaccadeTree.from_dict(tree.to_dict())
    assert again.to_dict() == tree.to_dict()


def test_corrupt_tree_dict_is_refused():
    data, _ = two_level_tree()
    data = data.to_dict()
    data["nodes"][0]["children"].append([9, 1234])
    with pytest.raises(ValueError, match="not in the tree"):
        SaccadeTree.from_dict(data)


def test_pruning_collapses_agreeing_leaves_and_never_changes_a_greedy_action():
    rng = np.random.default_rng(0)
    unreached = 0  # leaves rule (1) was offered to drop
    for trial in range(20):
        tree = SaccadeTree()
        q_table = QTable(3)
        leaves = [0]
        for _ in range(6):  # grow a random tree over two FOAs with three words each
            leaf = leaves.pop(int(rng.integers(len(leaves))))
            foas = {t for t in tree.path_tests(leaf)}
            free = [SaccadeTest(x, 0) for x in range(4) if SaccadeTest(x, 0) not in foas]
            if not free:
                leaves.append(leaf)
                continue
            leaves += tree.split(leaf, free[0], {0: 1, 1: 1, 2: 1})
        for leaf in tree.leaves():
            q_table.rows[leaf] = rng.choice([0.0, 0.5, 1.0], size=3) + rng.normal(0, 1e-3, 3) * (trial % 2)
        percepts = [FakePercept({(x, 0): w[x] for x in range(4)}) for w in itertools.product(range(3), repeat=4)]
        reached = [tree.traverse(p).leaf for p in percepts]
        before = [q_table.greedy(leaf) for leaf in reached]
        n_before = tree.n_leaves
        # rule (1) too, on real counts in half the trials: the leaves some images reached,
        # the others never; only the images that reached a counted leaf keep their action
        visits = None
        if trial >= 10:
            counted = Counter(leaf for leaf in reached if rng.random() < 0.5)
            visits = {leaf: counted.get(leaf, 0) for leaf in tree.leaves()}
            unreached += sum(count == 0 for count in visits.values())
        prune(tree, q_table, visits)
        after = [q_table.greedy(tree.traverse(p).leaf) for p in percepts]
        if visits is None:
            assert after == before
        else:
            kept = [i for i, leaf in enumerate(reached) if visits[leaf] > 0]
            assert kept and [after[i] for i in kept] == [before[i] for i in kept]
        assert tree.n_leaves <= n_before
        for node in tree.nodes.values():  # nothing left that agrees everywhere
            if not node.is_leaf:
                greedy = {q_table.greedy(n) for n in tree.subtree(node.id) if tree.nodes[n].is_leaf}
                assert len(greedy) > 1
    assert unreached > 0


def test_pruning_drops_leaves_no_image_reached():
    tree, (a, b, c, d) = two_level_tree()
    q_table = QTable(2)
    q_table.rows.update({b: np.array([1.0, 0]), c: np.array([0, 1.0]), d: np.array([1.0, 0])})
    prune(tree, q_table, visits={b: 4, c: 0, d: 3})
    assert c not in tree.nodes
    assert tree.n_leaves == 1  # then a and the root agree everywhere and collapse
