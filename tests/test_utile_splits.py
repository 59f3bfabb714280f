"""Utile splits (AgentConfig.split_criterion="utile"): a split must change a child's best action."""

import numpy as np
import pytest

from learner import SaccadeTreeAgent
from learner.config import AgentConfig
from learner.memory import LeafMemory
from learner.refinement import best_split, utile_statistics, welch_p_value
from learner.tree import SaccadeTest
from tests.test_binary_splits import SETTINGS, OddOneOut, success_rate
from tests.test_past_percepts import SETTINGS as PAST_SETTINGS
from tests.test_past_percepts import CueThenChoice
from tests.test_past_percepts import success_rate as past_success_rate


def memory_of(rows, n_candidates=2):
    memory = LeafMemory(tuple(SaccadeTest(4 * i, 4) for i in range(n_candidates)))
    for *values, action, delta in rows:
        memory.add(values, action, delta, 0.0, 0, True)
    return memory


# The TD targets r + gamma V(s') by the two candidates' words (c0, c1) and the action:
# c0 tells how much action 0 earns, but action 0 stays best on both of its words; c1 tells
# where action 1 is better. Q(s) = (0.5, 0.3), so Delta = target - Q(s, a).
Q = np.array([0.5, 0.3])
TARGETS = {(0, 0): (1.0, 0.0), (1, 0): (0.2, 0.0), (0, 1): (1.0, 1.1), (1, 1): (0.2, 0.3)}
ROWS = [
    (c0, c1, action, target[action] + jitter - Q[action])
    for (c0, c1), target in TARGETS.items()
    for action in (0, 1)
    for jitter in (-0.01, 0.01, 0.0, 0.0)
]


def test_eq6_splits_on_one_actions_errors_utile_on_the_best_action():
    memory = memory_of(ROWS)
    assert best_split(memory, 2).candidate == 0  # the largest reduction: action 0's errors
    utile = best_split(memory, 2, criterion="utile", q_values=Q)
    assert utile.candidate == 1 and utile.action == 1
    assert utile.value_counts == {0: 16, 1: 16}


def test_utile_gain_is_the_value_of_acting_apart_and_zero_without_it():
    memory = memory_of(ROWS)
    targets = Q[memory.actions] + memory.deltas
    gain, p_value, action = utile_statistics(targets, memory.actions, memory.values[:, 1], 2)
    # Child c1 = 1 (half the items): action 1's mean target 0.7 against action 0's 0.6.
    assert gain == pytest.approx(0.5 * (0.7 - 0.6))
    assert action == 1
    assert utile_statistics(targets, memory.actions, memory.values[:, 0], 2)[0] == 0.0
    # c0 mixes action 0's targets (0.2 and 1.0) within the child: the t-test is weak, and a
    # level it does not pass leaves nothing to gain.
    assert 0.1 < p_value < 0.5
    assert best_split(memory, 2, max_p_value=0.1, criterion="utile", q_values=Q) is None


def test_utile_needs_q_values_and_a_known_criterion():
    with pytest.raises(ValueError, match="q_values"):
        best_split(memory_of(ROWS), 2, criterion="utile")
    with pytest.raises(ValueError, match="criterion must be one of"):
        best_split(memory_of(ROWS), 2, criterion="gini")
    with pytest.raises(ValueError, match="split_criterion must be one of"):
        AgentConfig(split_criterion="gini")


def test_utile_splits_solve_the_task_and_a_seed_gives_the_same_tree():
    env = OddOneOut()
    agent = SaccadeTreeAgent(split_criterion="utile", **SETTINGS).learn(env)
    again = SaccadeTreeAgent(split_criterion="utile", **SETTINGS).learn(OddOneOut())
    assert again.to_dict()["tree"] == agent.to_dict()["tree"]
    assert success_rate(agent, env) == 1.0


def test_welch_p_value_is_scipys_one_sided_test_and_handles_constant_samples():
    from scipy.stats import ttest_ind

    rng = np.random.default_rng(0)
    ours, theirs = rng.normal(0.3, 1.0, 12), rng.normal(0.0, 0.5, 7)
    expected = ttest_ind(ours, theirs, equal_var=False, alternative="greater").pvalue
    assert welch_p_value(ours, theirs) == pytest.approx(expected)
    assert welch_p_value(np.full(3, -0.5), np.full(4, -1.0)) == 0.0
    assert welch_p_value(np.full(3, -1.0), np.full(4, -1.0)) == 1.0


def test_items_carry_the_discounted_return_that_followed_them(monkeypatch):
    import learner.growth

    seen = []

    def recording(memory, *args, **kwargs):
        seen.append(memory)
        return best_split(memory, *args, **kwargs)

    monkeypatch.setattr(learner.growth, "best_split", recording)
    settings = {**PAST_SETTINGS, "max_iterations": 1, "discount": 0.8}
    SaccadeTreeAgent(split_criterion="utile-return", **settings).learn(CueThenChoice())
    items = [(step, r) for m in seen for step, r in zip(m.to_dict()["steps"], m.returns, strict=True)]
    assert items and all(np.isfinite(r) for _, r in items)
    for (reward, _, terminated), value in items:
        # The choice ends the episode (its return is its reward); the cue's step earns 0 and
        # is followed by the choice's +-1.
        if terminated:
            assert value == reward
        else:
            assert abs(value) == pytest.approx(0.8)
    loaded = LeafMemory.from_dict(seen[0].candidates, seen[0].to_dict())
    assert np.array_equal(loaded.returns, seen[0].returns)


def test_utile_return_splits_find_a_cue_seen_before():
    env = CueThenChoice()
    agent = SaccadeTreeAgent(split_criterion="utile-return", n_past_candidates=2, **PAST_SETTINGS).learn(env)
    assert past_success_rate(agent, env) == 1.0
