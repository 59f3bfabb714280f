"""Colour words (learner/colour.py): local, never EMPTY, telling colours apart, saved exactly."""

import numpy as np
import pytest

from learner import AgentConfig, SaccadeTreeAgent
from learner.colour import ColourCodebook, colour_features, disc_mask
from learner.foa import FoaExtractor, codebook_from_dict, make_codebook

COLOURS = [(230, 200, 10), (30, 70, 220), (120, 120, 120), (200, 60, 40)]


def patches(size=60):
    """Images made of four flat colour quadrants, with a little noise."""
    rng = np.random.default_rng(0)
    images = []
    for shift in range(6):
        image = np.zeros((size, size, 3), np.uint8)
        order = np.roll(np.arange(4), shift)
        half = size // 2
        for k, (row, col) in enumerate(((0, 0), (0, half), (half, 0), (half, half))):
            image[row : row + half, col : col + half] = COLOURS[order[k]]
        noise = rng.integers(-5, 6, image.shape)
        images.append(np.clip(image.astype(int) + noise, 0, 255).astype(np.uint8))
    return images


def test_features_read_only_the_disc():
    image = np.zeros((40, 40, 3), np.uint8)
    image[:, :] = (10, 200, 10)
    mask = disc_mask(5)
    inside = colour_features(image, 20, 20, mask)
    image[0:10, :] = (255, 0, 255)  # outside the disc of radius 5 at (20, 20)
    image[:, 0:10] = (255, 0, 255)
    assert np.array_equal(colour_features(image, 20, 20, mask), inside)
    assert mask.sum() == 81  # pixels within 5 of the centre


def test_each_colour_gets_its_own_word_and_none_is_empty():
    images = patches()
    codebook = ColourCodebook(8, radius=6, seed=0).fit(images)
    extractor = FoaExtractor(codebook, 6, "colour", cache_size=0)
    words = {extractor.word(images[0], x, y) for x, y in ((15, 15), (45, 15), (15, 45), (45, 45))}
    assert len(words) == 4 and codebook.empty not in words
    # The same colour anywhere reads the same word.
    # Image 3's quadrants are image 0's rolled by 3: its bottom right shows image 0's top left.
    assert extractor.word(images[3], 45, 45) == extractor.word(images[0], 15, 15)
    assert extractor.n_extractions == 6  # one square crop of side 2r + 1 a FOA, no full pass
    assert extractor.pixels_processed == 6 * disc_mask(6).size


def test_colour_codebook_round_trips_and_is_deterministic():
    images = patches()
    first = ColourCodebook(3, radius=5, seed=4).fit(images)
    again = ColourCodebook(3, radius=5, seed=4).fit(images)
    assert np.array_equal(first.centers_, again.centers_)
    restored = codebook_from_dict(first.to_dict())
    assert isinstance(restored, ColourCodebook)
    features = np.stack([first.features(images[1], x, 30) for x in range(5, 55, 5)])
    assert np.array_equal(restored.predict(features), first.predict(features))
    with pytest.raises(ValueError, match="unknown codebook kind"):
        codebook_from_dict({**first.to_dict(), "kind": "mystery"})


def test_extractor_and_codebook_must_agree():
    codebook = ColourCodebook(3, radius=5).fit(patches())
    with pytest.raises(ValueError, match="needs a SIFT codebook"):
        FoaExtractor(codebook, 5, "f2")
    with pytest.raises(ValueError, match="radius 5, not 7"):
        FoaExtractor(codebook, 7, "colour")
    assert isinstance(make_codebook(AgentConfig(extractor="colour")), ColourCodebook)


def test_an_agent_with_colour_words_saves_and_loads_exactly(tmp_path):
    import gymnasium

    from sim.gridworld import VisualGridworldEnv

    env = gymnasium.wrappers.TimeLimit(VisualGridworldEnv(), max_episode_steps=30)
    agent = SaccadeTreeAgent(
        extractor="colour", radius=10, n_codewords=6, max_episodes=20, max_iterations=3, seed=2
    ).learn(env)
    path = agent.save(tmp_path / "model.json")
    loaded = SaccadeTreeAgent.load(path)
    assert loaded.to_dict() == agent.to_dict()
    observation, _ = env.reset(seed=9)
    agent.begin_episode()
    loaded.begin_episode()
    assert loaded.decide(observation)[0] == agent.decide(observation)[0]
