"""Tests of what a FOA showed in a past percept (PastSaccadeTest): reading, drawing, learning."""

import gymnasium
import numpy as np
import pytest

from learner import AgentConfig, SaccadeTreeAgent
from learner import tree as tree_module
from learner.candidates import CandidateGenerator
from learner.history import NULL, History
from learner.tree import PastSaccadeTest, SaccadeTest, SaccadeTree

RED, BLUE, GREY = (220, 30, 30), (30, 30, 220), (128, 128, 128)


class CueThenChoice(gymnasium.Env):
    """A two-step memory task: the first image is a red or a blue cue, the second is
    always grey; there the action must name the cue (0 for red, 1 for blue): +1, else -1.
    The second decision's own image cannot tell the cue; only what was seen can."""

    ACTION_NAMES = ("red", "blue")

    def __init__(self):
        self.observation_space = gymnasium.spaces.Box(0, 255, (24, 24, 3), np.uint8)
        self.action_space = gymnasium.spaces.Discrete(2)

    @staticmethod
    def _image(colour):
        return np.full((24, 24, 3), colour, np.uint8)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.cue, self.step_index = int(self.np_random.integers(2)), 0
        return self._image((RED, BLUE)[self.cue]), {}

    def step(self, action):
        if self.step_index == 0:
            self.step_index = 1
            return self._image(GREY), 0.0, False, False, {}
        return self._image(GREY), 1.0 if action == self.cue else -1.0, True, False, {}


class FakePercept:
    def __init__(self, words, history):
        self.words, self.history = words, history

    def word(self, x, y):
        return self.words[(x, y)]


def test_a_past_saccade_reads_the_word_seen_lag_steps_ago_and_null_before():
    history = History(2)
    test = PastSaccadeTest(5, 6, lag=2)
    assert test.read(FakePercept({}, history)) == NULL
    history.push(0, 1, FakePercept({(5, 6): 3}, history))
    assert test.read(FakePercept({}, history)) == NULL  # only one step back so far
    history.push(1, 2, FakePercept({(5, 6): 4}, history))
    assert test.read(FakePercept({}, history)) == 3
    assert PastSaccadeTest(5, 6, lag=1).read(FakePercept({}, history)) == 4
    assert tree_module.test_from_dict(test.to_dict()) == test
    with pytest.raises(ValueError, match="lag"):
        PastSaccadeTest(1, 1, lag=0)


def test_past_saccades_are_not_part_of_the_scanpath():
    tree = SaccadeTree()
    a, _ = tree.split(0, PastSaccadeTest(5, 5, 1), {NULL: 1, 2: 1})
    tree.split(a, SaccadeTest(7, 7), {0: 1})
    history = History(1)
    visit = tree.traverse(FakePercept({(7, 7): 0}, history))
    assert visit.scanpath == ((7, 7),) and visit.words == (0,)


def test_candidates_offer_distinct_past_foas_within_the_lags():
    generator = CandidateGenerator(64, 48, 5, 4, n_past=6, past_lags=3)
    rng = np.random.default_rng(0)
    drawn = generator.draw([PastSaccadeTest(10, 10, 1)], rng)
    past = [t for t in drawn if isinstance(t, PastSaccadeTest)]
    assert len(past) == 6 and len(set(past)) == 6
    assert {t.lag for t in past} <= {1, 2, 3}
    assert all(5 <= t.x < 59 and 5 <= t.y < 43 for t in past)
    assert PastSaccadeTest(10, 10, 1) not in drawn
    # None asked for: none drawn, and the generator's draws are those of before.
    plain = CandidateGenerator(64, 48, 5, 4)
    assert plain.draw([], np.random.default_rng(1)) == CandidateGenerator(
        64, 48, 5, 4, n_past=0, past_lags=3
    ).draw([], np.random.default_rng(1))


def test_settings_are_checked():
    with pytest.raises(ValueError, match="past_lags"):
        AgentConfig(n_past_candidates=2, past_lags=0)
    with pytest.raises(ValueError, match="image-locked"):
        AgentConfig(n_past_candidates=2, saccade_frame="anchored")


def success_rate(agent, env, episodes=40):
    wins = 0
    for seed in range(episodes):
        observation, _ = env.reset(seed=10_000 + seed)
        agent.begin_episode()
        for _ in range(2):
            observation, reward, terminated, _, _ = env.step(agent.act(observation))
        wins += reward > 0
    return wins / episodes


SETTINGS = dict(
    extractor="colour", radius=4, n_codewords=3, n_candidates=2, max_episodes=60,
    max_iterations=6, codebook_images=12, seed=0,
)


def test_only_a_memory_of_the_cue_solves_the_cue_task():
    env = CueThenChoice()
    remembering = SaccadeTreeAgent(n_past_candidates=2, **SETTINGS).learn(env)
    kinds = {n.test.kind for n in remembering.tree_.nodes.values() if n.test is not None}
    assert "past-saccade" in kinds
    assert success_rate(remembering, env) == 1.0
    memoryless = SaccadeTreeAgent(**SETTINGS).learn(env)
    assert success_rate(memoryless, env) < 0.8


def test_the_same_seed_gives_the_same_tree_and_the_model_round_trips(tmp_path):
    env = CueThenChoice()
    first = SaccadeTreeAgent(n_past_candidates=2, **SETTINGS).learn(env)
    second = SaccadeTreeAgent(n_past_candidates=2, **SETTINGS).learn(env)
    assert first.to_dict()["tree"] == second.to_dict()["tree"]
    loaded = SaccadeTreeAgent.load(first.save(tmp_path / "model.json"))
    assert loaded.to_dict()["tree"] == first.to_dict()["tree"]
    assert success_rate(loaded, env) == success_rate(first, env)
