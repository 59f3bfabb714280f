"""Binary splits (AgentConfig.binary_splits): one value against the rest, end to end."""

import gymnasium
import numpy as np
import pytest

from experiments.tree_view import edge_label, node_label
from learner import EqualsTest, SaccadeTreeAgent
from learner import tree as tree_module
from learner.history import History
from learner.memory import LeafMemory
from learner.refinement import best_split
from learner.tree import HistoryTest, SaccadeTest, SaccadeTree

COLOURS = ((220, 30, 30), (30, 30, 220), (30, 200, 30), (128, 128, 128))


class OddOneOut(gymnasium.Env):
    """One decision on a plain image of one of four colours: action 1 pays +1 on red and -1
    elsewhere, action 0 the reverse. Two states suffice (red, not red); a child per colour
    needs four."""

    ACTION_NAMES = ("other", "red")

    def __init__(self):
        self.observation_space = gymnasium.spaces.Box(0, 255, (24, 24, 3), np.uint8)
        self.action_space = gymnasium.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.colour = int(self.np_random.integers(len(COLOURS)))
        return np.full((24, 24, 3), COLOURS[self.colour], np.uint8), {}

    def step(self, action):
        red = self.colour == 0
        image = np.zeros((24, 24, 3), np.uint8)
        return image, 1.0 if (action == 1) == red else -1.0, True, False, {}


def memory_of(candidates, rows):
    memory = LeafMemory(tuple(candidates))
    for *values, action, delta in rows:
        memory.add(values, action, delta, 0.0, 0, True)
    return memory


# Word 2 at the FOA is the odd one out: its TD errors differ, words 0, 1 and 3 agree.
ROWS = [(word, 0, delta) for word, delta in [(0, 0.1), (1, 0.1), (3, 0.1), (2, -0.9)] * 6]


def test_a_binary_split_singles_out_the_value_that_differs():
    foa = SaccadeTest(5, 5)
    split = best_split(memory_of([foa], ROWS), n_actions=1, binary=True)
    assert split.value == 2 and split.value_counts == {0: 18, 1: 6}
    # The paper's split: a child per word, the same reduction spread over four children.
    plain = best_split(memory_of([foa], ROWS), n_actions=1)
    assert plain.value is None and plain.value_counts == {0: 6, 1: 6, 2: 6, 3: 6}
    assert split.gain == pytest.approx(plain.gain)


def test_by_significance_a_binary_split_beats_the_split_into_every_value():
    # The same gain on fewer degrees of freedom: the two-group F-test is the more significant.
    noisy = [(w, 0, d + 0.05 * (-1) ** i) for i, (w, _, d) in enumerate(ROWS)]
    split = best_split(memory_of([SaccadeTest(5, 5)], noisy), 1, by_significance=True, binary=True)
    assert split.value == 2


def test_two_valued_and_state_tests_keep_their_own_children():
    state = HistoryTest(1, "state")
    rows = [(7, 0, 0.5), (8, 0, -0.5), (9, 0, 0.0)] * 4
    split = best_split(memory_of([state], rows), n_actions=1, binary=True)
    assert split.value is None and set(split.value_counts) == {7, 8, 9}
    two = [(0, 0, 0.5), (1, 0, -0.5)] * 4
    split = best_split(memory_of([SaccadeTest(1, 1)], two), n_actions=1, binary=True)
    assert split.value is None and split.value_counts == {0: 4, 1: 4}
    with pytest.raises(ValueError, match="cannot wrap"):
        EqualsTest(state, 3)


class FakePercept:
    def __init__(self, words):
        self.words, self.history = words, History(1)

    def word(self, x, y):
        return self.words[(x, y)]


def test_an_equals_test_reads_yes_or_no_and_keeps_the_word_on_the_scanpath():
    test = EqualsTest(SaccadeTest(4, 6), 2)
    assert tree_module.test_from_dict(test.to_dict()) == test
    tree = SaccadeTree()
    no, yes = tree.split(0, test, {0: 3, 1: 2})
    for word, leaf in ((2, yes), (5, no), (0, no)):
        visit = tree.traverse(FakePercept({(4, 6): word}))
        assert visit.leaf == leaf and visit.scanpath == ((4, 6),) and visit.words == (word,)
    assert node_label(test) == "FOA\n(4,6)\n= 2?"
    assert edge_label(test, 1, 8, ("l", "r")) == "yes"


SETTINGS = dict(
    extractor="colour", radius=4, n_codewords=4, n_candidates=2, max_episodes=80,
    max_iterations=4, codebook_images=16, seed=0,
)


def success_rate(agent, env, episodes=40):
    wins = 0
    for seed in range(episodes):
        observation, _ = env.reset(seed=10_000 + seed)
        agent.begin_episode()
        _, reward, _, _, _ = env.step(agent.act(observation))
        wins += reward > 0
    return wins / episodes


def test_binary_splits_solve_the_task_with_two_states_and_round_trip(tmp_path):
    env = OddOneOut()
    binary = SaccadeTreeAgent(binary_splits=True, **SETTINGS).learn(env)
    assert isinstance(binary.tree_.nodes[binary.tree_.root].test, EqualsTest)
    assert binary.tree_.n_leaves == 2
    assert success_rate(binary, env) == 1.0
    plain = SaccadeTreeAgent(**SETTINGS).learn(env)
    assert plain.tree_.n_leaves == 4 and success_rate(plain, env) == 1.0
    again = SaccadeTreeAgent(binary_splits=True, **SETTINGS).learn(env)
    assert again.to_dict()["tree"] == binary.to_dict()["tree"]
    loaded = SaccadeTreeAgent.load(binary.save(tmp_path / "model.json"))
    assert loaded.to_dict()["tree"] == binary.to_dict()["tree"]
