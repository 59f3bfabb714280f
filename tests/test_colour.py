"""Colour words (learner/colour.py): local, never EMPTY, telling colours apart, saved exactly."""

import cv2
import numpy as np
import pytest

from learner import AgentConfig, SaccadeTreeAgent
from learner.colour import ColourCodebook, colour_features, colour_features_at, disc_mask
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


def striped(size=60, period=8, horizontal=False, flat=False):
    """A grey image of mean 128: flat, or stripes of 96 and 160, ``period`` pixels a pair."""
    image = np.full((size, size, 3), 128, np.uint8)
    if not flat:
        dark = (np.arange(size) % period) < period // 2
        if horizontal:
            image[dark, :] = 96
            image[~dark, :] = 160
        else:
            image[:, dark] = 96
            image[:, ~dark] = 160
    return image


def test_gradient_features_have_their_shape_and_read_only_the_disc():
    from learner.colour import N_FEATURES, N_GRADIENT_FEATURES

    mask = disc_mask(6)
    image = striped(40)
    both = colour_features(image, 20, 20, mask, gradient=True)
    assert both.shape == (N_FEATURES + N_GRADIENT_FEATURES,) and both.dtype == np.float32
    assert np.array_equal(both[:N_FEATURES], colour_features(image, 20, 20, mask))
    assert np.all(both[N_FEATURES:] >= 0) and both[N_FEATURES:-1].sum() <= 1
    flat = colour_features(striped(40, flat=True), 20, 20, mask, gradient=True)
    assert np.all(flat[N_FEATURES:] == 0)  # no edge, no gradient
    image[0:10, :] = (255, 0, 255)  # outside the crop of side 2r + 1 at (20, 20)
    image[:, 0:10] = (255, 0, 255)
    assert np.array_equal(colour_features(image, 20, 20, mask, gradient=True), both)


def test_gradient_words_tell_textures_of_one_colour_apart_and_are_never_empty():
    images = [striped(), striped(horizontal=True), striped(flat=True)] + patches()
    codebook = ColourCodebook(8, radius=8, seed=0, gradient=True).fit(images)
    extractor = FoaExtractor(codebook, 8, "colour-gradient", cache_size=0)
    vertical, horizontal, flat = (extractor.word(image, 30, 30) for image in images[:3])
    mask = disc_mask(8)
    # The same mean and spread of colour: the colour features alone cannot tell them apart.
    assert np.array_equal(colour_features(images[0], 30, 30, mask), colour_features(images[1], 30, 30, mask))
    assert vertical != horizontal
    assert flat not in (vertical, horizontal)
    words = {extractor.word(images[3], x, y) for x in range(8, 52, 4) for y in range(8, 52, 4)}
    assert codebook.empty not in words | {vertical, horizontal, flat}
    assert extractor.pixels_processed == extractor.n_extractions * mask.size  # one crop a FOA


def test_gradient_codebook_round_trips_and_must_match_its_extractor():
    images = [striped(), striped(horizontal=True)] + patches()
    first = ColourCodebook(4, radius=5, seed=3, gradient=True).fit(images)
    restored = codebook_from_dict(first.to_dict())
    assert restored.gradient and restored.to_dict() == first.to_dict()
    features = np.stack([first.features(images[k], x, 30) for k in range(3) for x in range(5, 55, 5)])
    assert np.array_equal(restored.predict(features), first.predict(features))
    old = {k: v for k, v in ColourCodebook(3, radius=5).fit(patches()).to_dict().items() if k != "gradient"}
    assert codebook_from_dict(old).gradient is False  # saved before gradient words: colour only
    with pytest.raises(ValueError, match="shape"):
        codebook_from_dict({**first.to_dict(), "gradient": False})
    with pytest.raises(ValueError, match="with gradient features"):
        FoaExtractor(ColourCodebook(3, radius=5).fit(patches()), 5, "colour-gradient")
    with pytest.raises(ValueError, match="without gradient features"):
        FoaExtractor(first, 5, "colour")
    with pytest.raises(ValueError, match="needs a SIFT codebook"):
        FoaExtractor(first, 5, "f1")
    made = make_codebook(AgentConfig(extractor="colour-gradient"))
    assert isinstance(made, ColourCodebook) and made.gradient
    assert not make_codebook(AgentConfig(extractor="colour")).gradient
    with pytest.raises(ValueError, match="extractor must be one of"):
        AgentConfig(extractor="gradient")


def test_an_agent_with_colour_gradient_words_saves_and_loads_exactly(tmp_path):
    import gymnasium

    from sim.gridworld import VisualGridworldEnv

    env = gymnasium.wrappers.TimeLimit(VisualGridworldEnv(), max_episode_steps=30)
    agent = SaccadeTreeAgent(
        extractor="colour-gradient", radius=10, n_codewords=6, max_episodes=20, max_iterations=3, seed=2
    ).learn(env)
    assert agent.codebook_.gradient and agent.perception_cost()["empty_fraction"] == 0
    path = agent.save(tmp_path / "model.json")
    loaded = SaccadeTreeAgent.load(path)
    assert loaded.to_dict() == agent.to_dict()
    assert loaded.codebook_.gradient
    observation, _ = env.reset(seed=9)
    agent.begin_episode()
    loaded.begin_episode()
    assert loaded.decide(observation)[0] == agent.decide(observation)[0]


@pytest.mark.parametrize("radius", [5, 20])
def test_a_batch_of_foas_reads_what_each_foa_reads_alone_bit_for_bit(radius):
    # colour_features_at converts the box around all the FOAs at once; the words must not
    # move, so every number must equal the one-FOA reading and numpy's definition of phi
    rng = np.random.default_rng(radius)
    mask = disc_mask(radius)
    for shape in ((90, 120, 3), (90, 120)):
        image = rng.integers(0, 256, shape, dtype=np.uint8)
        xs = rng.integers(radius, 120 - radius, 30)
        ys = rng.integers(radius, 90 - radius, 30)
        points = [(int(x), int(y)) for x, y in zip(xs, ys, strict=True)]
        for gradient in (False, True):
            batch = colour_features_at(image, points, mask, gradient)
            for row, (x, y) in zip(batch, points, strict=True):
                assert np.array_equal(row, colour_features(image, x, y, mask, gradient))
        rgb = image if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2RGB)
        for row, (x, y) in zip(colour_features_at(image, points, mask), points, strict=True):
            crop = rgb[y - radius : y + radius + 1, x - radius : x + radius + 1]
            lab = cv2.cvtColor(np.ascontiguousarray(crop), cv2.COLOR_RGB2LAB)
            lab = lab[mask].astype(np.float64)  # phi in double precision, then float32
            phi = np.array([*lab.mean(axis=0), lab[:, 0].std()], dtype=np.float32)
            assert np.array_equal(row[:3], phi[:3])  # sums of 8-bit values: exact
            assert row[3] == pytest.approx(phi[3], rel=1e-6)  # one rounding apart at most


def test_words_of_a_batch_are_the_words_one_at_a_time_with_the_same_counts():
    images = patches()
    codebook = ColourCodebook(4, 5, seed=0).fit(images)
    points = [(10, 10), (40, 12), (25, 30), (10, 10), (48, 50)]  # one FOA twice
    alone, batch = (FoaExtractor(codebook, 5, "colour", cache_size=0) for _ in range(2))
    for image in images:
        assert batch.words(image, points) == [alone.word(image, x, y) for x, y in points]
    assert batch.words_read == alone.words_read == len(points) * len(images)
    assert batch.n_extractions == len(set(points)) * len(images)  # the repeat computed once
    assert batch.pixels_processed == batch.n_extractions * (2 * 5 + 1) ** 2  # a FOA's crop
    cached = FoaExtractor(codebook, 5, "colour")
    key = cached.image_key(images[0])
    first = cached.words(images[0], points, key)
    assert cached.words(images[0], points, key) == first and cached.cache_hits == len(points)
