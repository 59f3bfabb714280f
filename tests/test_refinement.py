"""eq. 6, Table II and the split choice, against numbers worked out by hand."""

import numpy as np
import pytest

from learner.memory import LeafMemory, action_variances, is_aliased, largest_mean_delta
from learner.refinement import best_split, variance_reduction
from learner.tree import HistoryTest, SaccadeTest


def memory_of(candidates, rows):
    memory = LeafMemory(tuple(candidates))
    for *values, action, delta in rows:
        memory.add(values, action, delta, 0.0, 0, True)
    return memory


def test_variance_reduction_matches_hand_computation():
    # L_a = [1, 1, -1, -1]: variance 1. Splitting on values [0, 0, 1, 1] leaves
    # two pure groups (variance 0): gain 1. Values [0, 1, 0, 1] leave groups
    # {1, -1} and {1, -1} of variance 1 each: gain 0.
    deltas = np.array([1.0, 1.0, -1.0, -1.0])
    assert variance_reduction(deltas, [0, 0, 1, 1]) == pytest.approx(1.0)
    assert variance_reduction(deltas, [0, 1, 0, 1]) == pytest.approx(0.0)
    # [0, 0, 3, 3, 6]: mean 2.4, variance 25.2/5 = 5.04; groups [0, 0, 3] (variance 2)
    # and [3, 6] (variance 2.25) weigh 3/5*2 + 2/5*2.25 = 2.1: gain 2.94
    assert variance_reduction([0, 0, 3, 3, 6], [7, 7, 7, 2, 2]) == pytest.approx(2.94)


def test_table_ii_aliasing_threshold():
    memory = memory_of([SaccadeTest(5, 5)], [(0, 0, 0.5), (0, 0, 0.5), (1, 1, 0.0), (1, 1, 0.5)])
    # action 0 has variance 0, action 1 variance 0.0625 (exact in binary)
    assert action_variances(memory.actions, memory.deltas, 2).tolist() == [0.0, 0.0625]
    assert is_aliased(memory, 2, aliasing_threshold=0.06)
    assert not is_aliased(memory, 2, aliasing_threshold=0.0625)  # strictly greater (Table II line 4)
    assert largest_mean_delta(memory, 2) == pytest.approx(0.5)


def test_best_split_picks_the_discriminating_foa_and_reports_all_observed_values():
    a, b = SaccadeTest(10, 10), SaccadeTest(30, 30)
    rows = [(0, 4, 1, 1.0), (0, 5, 1, 1.0), (2, 4, 1, -1.0), (2, 5, 1, -1.0), (3, 4, 0, 0.0)]
    split = best_split(memory_of([a, b], rows), n_actions=2)
    assert split.candidate == 0 and split.action == 1
    assert split.gain == pytest.approx(1.0)
    # children for every value seen at p* among all items, action 0's included
    assert split.value_counts == {0: 2, 2: 2, 3: 1}


def test_history_candidate_wins_when_images_alias():
    # Same word everywhere (the Fig. 5 case): only the previous action tells the items apart.
    foa, previous_action = SaccadeTest(10, 10), HistoryTest(1, "action")
    rows = [(3, 1, 2, 0.9), (3, 1, 2, 0.9), (3, 3, 2, -0.5), (3, 3, 2, -0.5), (3, -1, 2, 0.2)]
    split = best_split(memory_of([foa, previous_action], rows), n_actions=4)
    assert split.candidate == 1
    assert set(split.value_counts) == {1, 3, -1}


def test_no_split_when_nothing_reduces_variance():
    rows = [(1, 0, 1.0), (1, 0, -1.0), (1, 0, 1.0), (1, 0, -1.0)]
    assert best_split(memory_of([SaccadeTest(3, 3)], rows), n_actions=1) is None


def test_memory_rejects_wrong_number_of_values():
    with pytest.raises(ValueError, match="expected 2 candidate values"):
        LeafMemory((SaccadeTest(1, 1), SaccadeTest(2, 2))).add([0], 0, 0.0, 0.0, 0, True)


def test_rare_values_get_no_child_of_their_own_and_go_with_the_commonest():
    foa = SaccadeTest(5, 5)
    # Values 0 (x4) and 1 (x4) tell the TD errors apart; value 2 is read once.
    rows = [(0, 0, 1.0)] * 4 + [(1, 0, -1.0)] * 4 + [(2, 0, -1.0)]
    assert set(best_split(memory_of([foa], rows), 1).value_counts) == {0, 1, 2}
    split = best_split(memory_of([foa], rows), 1, min_child_items=2)
    assert split.value_counts == {0: 5, 1: 4}  # value 2's item counted with a commonest value
    # With no two values read often enough there is no split at all.
    assert best_split(memory_of([foa], rows), 1, min_child_items=5) is None


def test_a_split_must_pass_its_f_test_when_asked():
    foa = SaccadeTest(5, 5)
    rng = np.random.default_rng(0)
    noise = [(int(v), 0, float(d)) for v, d in zip(rng.integers(0, 2, 200), rng.normal(0, 1, 200), strict=True)]
    signal = [(v, 0, float(d) + (2.0 if v else 0.0)) for v, _, d in noise]
    # eq. 6 alone splits on noise: some reduction is always above min_gain.
    assert best_split(memory_of([foa], noise), 1) is not None
    assert best_split(memory_of([foa], noise), 1, max_p_value=0.001) is None
    assert best_split(memory_of([foa], signal), 1, max_p_value=0.001) is not None


def test_the_f_test_agrees_with_scipy_one_way_anova():
    from scipy.stats import f_oneway

    from learner.refinement import split_statistics

    deltas = np.array([0.1, 0.4, 0.35, -0.2, -0.5, 0.0, 0.9, 1.1])
    values = np.array([0, 0, 0, 1, 1, 1, 2, 2])
    gain, p_value = split_statistics(deltas, values)
    assert gain == pytest.approx(variance_reduction(deltas, values))
    assert p_value == pytest.approx(f_oneway(*(deltas[values == v] for v in range(3))).pvalue)
