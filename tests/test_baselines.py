"""The tabular Q-learning baseline on the true position (paper Fig. 4a) on the real 4x4 gridworld."""

import json

import pytest
from gymnasium.wrappers import TimeLimit

from learner import NotFittedError
from learner.qtable import QTable
from learner.tabular import TabularQAgent
from sim.gridworld import VisualGridworldEnv


@pytest.fixture
def grid(textured_images):
    return TimeLimit(VisualGridworldEnv(images=textured_images), max_episode_steps=100)


def test_learns_a_shortest_path_at_every_cell(grid):
    # epsilon 0.5: with 0.2, cell 2 (rarely visited) can keep "left" after 200 episodes.
    agent = TabularQAgent(n_episodes=200, epsilon=0.5, seed=0).learn(grid)
    world = grid.unwrapped
    for cell in world.free_cells():
        assert agent.act({"cell": cell}) in world.optimal_actions(cell), cell
    # One state per free non-goal cell: the terminal goal never gets a row.
    assert agent.summary()["n_states"] == len(world.free_cells()) == 13
    assert len(agent.curve_) == len(agent.steps_) == 200
    assert max(agent.curve_[-20:]) == 1.0


def test_same_seed_same_table(grid, textured_images):
    first = TabularQAgent(n_episodes=40, seed=5).learn(grid)
    again = TabularQAgent(n_episodes=40, seed=5).learn(
        TimeLimit(VisualGridworldEnv(images=textured_images), max_episode_steps=100)
    )
    assert first.curve_ == again.curve_
    assert first.q_table_.to_dict() == again.q_table_.to_dict()


def test_acting_before_learning_raises():
    with pytest.raises(NotFittedError, match="call learn"):
        TabularQAgent().act({"cell": 1})


@pytest.mark.parametrize(
    ("setting", "value", "message"),
    [
        ("learning_rate", 0.0, "learning_rate"),
        ("discount", 1.5, "discount"),
        ("epsilon", -0.1, "epsilon"),
        ("n_episodes", 0, "n_episodes"),
    ],
)
def test_bad_settings_raise(setting, value, message):
    with pytest.raises(ValueError, match=message):
        TabularQAgent(**{setting: value})


def test_missing_position_names_the_key(grid):
    with pytest.raises(ValueError, match="'position_id'"):
        TabularQAgent(n_episodes=1, state_key="position_id").learn(grid)


def test_save_and_load_give_the_same_greedy_policy(grid, tmp_path):
    agent = TabularQAgent(n_episodes=30, seed=2).learn(grid)
    path = agent.save(tmp_path / "table.json", context={"states": "cells"})
    again = TabularQAgent.load(path)
    world = grid.unwrapped
    assert [again.act({"cell": c}) for c in world.free_cells()] == [
        agent.act({"cell": c}) for c in world.free_cells()
    ]
    assert again.q_table_.to_dict() == agent.q_table_.to_dict()
    assert (again.curve_, again.steps_, again.context_) == (agent.curve_, agent.steps_, {"states": "cells"})
    assert again.learning_rate == agent.learning_rate and again.state_key == agent.state_key


def test_tuple_states_come_back_as_tuples(tmp_path):
    agent = TabularQAgent(n_episodes=1, state_key="state")
    agent.q_table_ = QTable(3)
    agent.q_table_.row((2, 5, 11))[1] = 0.5
    agent.curve_, agent.steps_ = [0.5], [1]
    again = TabularQAgent.load(agent.save(tmp_path / "table.json"))
    assert again.act({"state": (2, 5, 11)}) == 1
    assert list(again.q_table_.rows) == [(2, 5, 11)]


def test_load_refuses_other_files(tmp_path):
    other = tmp_path / "model.json"
    other.write_text(json.dumps({"format": "saccade-tree-model"}))
    with pytest.raises(ValueError, match="not a readable tabular Q table"):
        TabularQAgent.load(other)
    with pytest.raises(FileNotFoundError, match="no tabular Q file"):
        TabularQAgent.load(tmp_path / "missing.json")
