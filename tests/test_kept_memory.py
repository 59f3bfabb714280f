"""Kept memory (``AgentConfig.kept_items``): a leaf's items carried across tree-update phases,
their TD errors recomputed with the current Q (U-Tree's instances). A run resumed with a kept memory: tests/test_agent.py."""

import pytest

from learner import SaccadeTreeAgent
from learner.memory import LeafMemory
from learner.tree import SaccadeTest, SaccadeTree
from tests.test_past_percepts import SETTINGS, CueThenChoice, success_rate


def test_a_memory_keeps_its_newest_items_and_recomputes_their_td_errors():
    memory = LeafMemory((SaccadeTest(1, 1),))
    for k in range(5):  # values k, action k % 2, reward k, next state 10 + k, the last terminal
        memory.add([k], k % 2, -1.0, float(k), 10 + k, k == 4)
    memory.keep_last(3)
    assert memory.values[:, 0].tolist() == [2, 3, 4]
    # Delta = r + 0.5 * V(next) - Q(a) with V(next) = next state id and Q = (1, 2)
    memory.recompute_deltas(lambda a, r, s, done: r + (0.0 if done else 0.5 * s) - (1.0, 2.0)[a])
    assert memory.deltas.tolist() == [2 + 6 - 1, 3 + 6.5 - 2, 4 - 1]
    again = LeafMemory.from_dict(memory.candidates, memory.to_dict())
    assert again.to_dict() == memory.to_dict()


def test_a_state_split_since_is_worth_the_visit_weighted_mean_of_its_children():
    tree = SaccadeTree()
    left, right = tree.split(0, SaccadeTest(1, 1), {0: 3, 1: 1})
    worth = {left: 4.0, right: 8.0}
    assert tree.expected(left, worth.get) == 4.0
    assert tree.expected(0, worth.get) == pytest.approx((3 * 4 + 1 * 8) / 4)
    inner, outer = tree.split(right, SaccadeTest(2, 2), {5: 0, 6: 0})  # nothing counted: uniform
    worth.update({inner: 0.0, outer: 2.0})
    assert tree.expected(right, worth.get) == 1.0


def test_kept_items_let_a_leaf_split_on_evidence_no_single_phase_holds():
    # 8 episodes a phase give the root 16 items, fewer than mem_threshold's 20: only a memory
    # kept across phases reaches it, splits, and finds the cue.
    settings = {**SETTINGS, "n_past_candidates": 2, "max_episodes": 8, "mem_threshold": 20,
                "max_iterations": 12}
    env = CueThenChoice()
    forgetful = SaccadeTreeAgent(**settings).learn(env)
    assert forgetful.tree_.n_leaves == 1
    keeping = SaccadeTreeAgent(kept_items=200, **settings).learn(env)
    assert keeping.tree_.n_leaves > 1 and success_rate(keeping, env) == 1.0
    items = [r["memory_items"] for r in keeping.curve_ if r["memory_items"] is not None]
    assert max(items) > 16  # more than one phase's
    assert keeping.memories_ == {}  # nothing of it outlives learn()


def test_a_negative_bound_is_refused():
    with pytest.raises(ValueError, match="kept_items"):
        SaccadeTreeAgent(kept_items=-1)
