"""The FOA word cache is a pure speed-up: for a fixed seed it never changes what is learned."""

import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit

from learner import RLVCAgent, SaccadeTreeAgent
from learner.foa import FoaExtractor
from sim.gridworld import VisualGridworldEnv
from tests.conftest import textured_image

SETTINGS = {"seed": 5, "max_episodes": 8, "max_iterations": 2, "codebook_images": 16}


def learned(agent_class, **settings):
    grid = VisualGridworldEnv(images=np.stack([textured_image(seed) for seed in range(16)]))
    env = TimeLimit(grid, max_episode_steps=30)
    return agent_class(**SETTINGS, **settings).learn(env)


def model(agent) -> dict:
    data = agent.to_dict()
    return {"tree": data["tree"], "q_table": data["q_table"], "curve": data["progress"]["curve"]}


@pytest.mark.parametrize("agent_class", [SaccadeTreeAgent, RLVCAgent])
def test_cache_on_off_or_tiny_learns_the_same_tree(agent_class):
    cached = learned(agent_class)
    uncached = learned(agent_class, cache_size=0)
    tiny = learned(agent_class, cache_size=7)
    assert cached.tree_.n_leaves > 1, "the run must refine, or the comparison proves little"
    assert model(uncached) == model(cached)
    assert model(tiny) == model(cached)
    assert cached.perception_cost()["cache_hits"] > 0
    assert uncached.perception_cost()["cache_hits"] == 0
    assert uncached.perception_cost()["extractions"] > cached.perception_cost()["extractions"]
    assert len(tiny.extractor_._cache) <= 7


def test_image_key_tells_contents_and_shapes_apart():
    image = textured_image(0)
    same = image.copy()
    touched = image.copy()
    touched[10, 20, 1] ^= 1
    assert FoaExtractor.image_key(same) == FoaExtractor.image_key(image)
    assert FoaExtractor.image_key(touched) != FoaExtractor.image_key(image)
    assert FoaExtractor.image_key(image.reshape(32, 128, 3)) != FoaExtractor.image_key(image)
    # a non-contiguous view is keyed by its content, like a contiguous copy of it
    assert FoaExtractor.image_key(image[:, ::2]) == FoaExtractor.image_key(image[:, ::2].copy())
