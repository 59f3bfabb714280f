"""eq. 9's state reduction index and the perception cost per decision."""

import numpy as np
import pytest

from learner import RLVCAgent, SaccadeTest, SaccadeTree, SaccadeTreeAgent
from learner.measures import (
    agent_state_reduction_index,
    leaf_numbers_per_class,
    perception_cost_per_decision,
    state_reduction_index,
)
from sim.gridworld import VisualGridworldEnv


def test_sri_by_hand():
    # Class 1: one leaf -> 0. Class 2: [2, 4], population variance 1, mean 3 -> 1/3.
    assert state_reduction_index([[1, 1, 1], [2, 4]]) == pytest.approx((0 + 1 / 3) / 2)
    assert state_reduction_index([[5], [7]]) == 0.0


@pytest.mark.parametrize("numbers", [[], [[]], [[0, 1]]])
def test_sri_rejects_bad_numbers(numbers):
    with pytest.raises(ValueError):
        state_reduction_index(numbers)


class PixelPercept:
    """A saccade at (x, y) reads the pixel value there: words chosen by hand."""

    def __init__(self, image):
        self.image = image

    def word(self, x, y):
        return int(self.image[y][x])


class HandTreeAgent:
    """Just what the SRI helper uses of an agent, over a real tree."""

    def __init__(self, tree):
        self.tree_ = tree
        self.episodes = 0

    def begin_episode(self):
        self.episodes += 1

    def decide(self, image):
        return self.tree_.traverse(PixelPercept(image)), 0


def hand_tree() -> SaccadeTree:
    """root: word at (0,0) -> 0: leaf 1, 1: node 2; node 2: word at (1,0) -> 0: leaf 3, 1: leaf 4."""
    tree = SaccadeTree()
    _, right = tree.split(tree.root, SaccadeTest(0, 0), {0: 1, 1: 1})
    tree.split(right, SaccadeTest(1, 0), {0: 1, 1: 1})
    return tree


def test_leaf_numbers_follow_level_order_on_a_hand_built_tree():
    agent = HandTreeAgent(hand_tree())
    assert agent.tree_.leaf_numbers() == {1: 1, 3: 2, 4: 3}
    classes = [
        [np.array([[0, 0]]), np.array([[0, 1]])],  # both to leaf 1 -> [1, 1]
        [np.array([[1, 0]]), np.array([[1, 1]]), np.array([[1, 1]])],  # [2, 3, 3]
    ]
    assert leaf_numbers_per_class(agent, classes) == [[1, 1], [2, 3, 3]]
    assert agent.episodes == 5  # every image is its own decision, with no history
    # Class 2: mean 8/3, population variance 2/9, ratio 1/12; class 1: 0.
    assert agent_state_reduction_index(agent, classes) == pytest.approx(1 / 24)


@pytest.fixture(scope="module")
def learned():
    from tests.conftest import textured_image

    env = VisualGridworldEnv(images=np.stack([textured_image(s) for s in range(16)]))
    return env, SaccadeTreeAgent(seed=3, max_episodes=60).learn(env)


def test_one_view_per_class_gives_zero(learned):
    env, agent = learned
    classes = [[env.cell_image(cell)] * 3 for cell in env.free_cells()]
    assert agent_state_reduction_index(agent, classes) == 0.0


def test_perception_cost_counts_every_foa_and_restores_the_cache(learned):
    env, agent = learned
    images = [env.cell_image(cell) for cell in env.free_cells()]
    before = agent.perception_cost()
    cost = perception_cost_per_decision(agent, images)
    again = perception_cost_per_decision(agent, images)
    assert agent.perception_cost() == before
    assert agent.extractor_.cache_size > 0
    # Cache off: the same pixels each time, at least one FOA per decision when the tree has a test.
    assert cost["pixels"] == again["pixels"] > 0
    assert cost["extractions"] >= 1
    depth = max(agent.tree_.nodes[leaf].depth for leaf in agent.tree_.leaves())
    side = 2 * (agent.config.radius + agent.config.foa_margin) + 1
    assert cost["pixels"] <= depth * side * side


def test_rlvc_pays_a_full_image_pass_per_decision(textured_images):
    env = VisualGridworldEnv(images=textured_images)
    agent = RLVCAgent(seed=0, max_episodes=20, max_iterations=2).learn(env)
    images = [env.cell_image(cell) for cell in env.free_cells()]
    cost = perception_cost_per_decision(agent, images)
    assert agent.tree_.n_leaves > 1
    # One full-image pass per decision, whatever the depth: the bag of words is computed once.
    assert cost["pixels"] == 64 * 64
    assert cost["extractions"] == 1
