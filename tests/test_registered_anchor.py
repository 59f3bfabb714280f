"""The registered anchor (learner/anchor.py, ``anchor_kind="registered"``): a reference scene's
anchor carried into a view by the keypoints the view shares with the reference."""

import cv2
import numpy as np
import pytest

from learner import AgentConfig, SaccadeTreeAgent
from learner.anchor import (
    AnchorReferences,
    find_anchor,
    keypoint_step,
    registered_anchor,
    sampled_keypoints,
)
from learner.codebook import Codebook
from learner.foa import FoaExtractor, valid_centre_ranges
from learner.history import History
from learner.percept import Percept
from learner.tree import AnchoredSaccadeTest
from sim.gridworld import VisualGridworldEnv
from sim.scenes import load_scene
from tests.test_anchor import moved, view

SIZE = (640, 480)
# (angle in degrees, scale, shift in pixels), within the ranges of sim.scenes.view_transforms
TRANSFORMS = [(0.0, 1.0, (60, -40)), (20.0, 1.0, (30, 20)), (-15.0, 1.2, (-50, 30)), (10, 0.8, (0, 0))]
OFFSETS = [(0, 0), (-100, 20), (60, -70)]


@pytest.fixture(scope="module")
def scenes():
    return [load_scene(name, SIZE) for name in ("camera", "coins", "brick")]


@pytest.fixture(scope="module")
def references(scenes):
    return AnchorReferences.from_images(scenes[:2])  # brick is not among them


def test_each_reference_is_anchored_at_its_saliency_maximum(scenes, references):
    assert len(references) == 2
    for image, anchor in zip(scenes, references.anchors, strict=False):
        assert anchor == (find_anchor(image).x, find_anchor(image).y)
        found = registered_anchor(image, references)
        assert (found.x, found.y) == pytest.approx(anchor, abs=1.0)


@pytest.mark.parametrize("angle, scale, shift", TRANSFORMS)
def test_the_registered_anchor_lands_on_the_same_content(scenes, references, angle, scale, shift):
    xs, ys = valid_centre_ranges(*SIZE, 50)
    for image in scenes[:2]:  # coins: a texture where the saliency maximum jumps
        transformed, matrix = view(image, angle, scale, shift)
        before = registered_anchor(image, references, similarity=True)
        after = registered_anchor(transformed, references, similarity=True)
        assert np.hypot(*(moved(matrix, (before.x, before.y)) - (after.x, after.y))) <= 5.0
        assert after.scale / before.scale == pytest.approx(scale, rel=0.05)
        assert np.degrees(after.angle - before.angle) == pytest.approx(-angle, abs=2.0)
        inside = 0  # offsets whose target stays in the image (the others are clipped)
        for dx, dy in OFFSETS:  # with its frame, an offset follows the content too
            target = moved(matrix, before.place(dx, dy, xs, ys))
            if xs.start < target[0] < xs.stop - 1 and ys.start < target[1] < ys.stop - 1:
                assert np.hypot(*(np.subtract(after.place(dx, dy, xs, ys), target))) <= 8.0
                inside += 1
        assert inside > 0


def test_it_is_deterministic(scenes, references):
    transformed, _ = view(scenes[1], *TRANSFORMS[2])
    assert registered_anchor(transformed, references) == registered_anchor(transformed, references)
    again = AnchorReferences.from_images(scenes[:2])
    assert again.anchors == references.anchors
    assert all(np.array_equal(a, b) for a, b in zip(again.descriptors, references.descriptors, strict=True))


def test_views_of_a_held_scene_add_no_reference(scenes):
    shown = [scenes[0], view(scenes[0], *TRANSFORMS[1])[0], scenes[2], view(scenes[2], *TRANSFORMS[3])[0]]
    references = AnchorReferences.from_images(shown)
    assert len(references) == 2
    assert references.anchors[1] == (find_anchor(scenes[2]).x, find_anchor(scenes[2]).y)


def test_the_pixels_read_are_counted_and_an_unknown_scene_falls_back_to_the_maximum(
    scenes, references
):
    known = registered_anchor(scenes[0], references)
    assert keypoint_step(*SIZE) == 4 and known.pixels == 160 * 120
    maximum = find_anchor(scenes[2])
    unknown = registered_anchor(scenes[2], references)
    assert (unknown.x, unknown.y) == (maximum.x, maximum.y)
    assert unknown.pixels == 160 * 120 + maximum.pixels
    assert sampled_keypoints(scenes[0])[2] == 160 * 120


def test_the_extractor_counts_one_registered_anchor_per_image(scenes, references):
    image = scenes[1]
    codebook = Codebook(5, seed=0).fit(scenes)
    extractor = FoaExtractor(codebook, 50, cache_size=0, anchor_references=references)
    percept = Percept(image, extractor, History(0))
    words = [AnchoredSaccadeTest(dx, dy).read(percept) for dx, dy in OFFSETS]
    assert len(words) == len(OFFSETS)
    assert extractor.n_anchors == 1 and extractor.n_extractions == len(OFFSETS)
    anchor = registered_anchor(image, references)
    assert percept.anchor() == anchor
    foa_only = FoaExtractor(codebook, 50, cache_size=0)
    xs, ys = valid_centre_ranges(*SIZE, 50)
    foa_only.words(image, [anchor.place(dx, dy, xs, ys) for dx, dy in OFFSETS])
    assert extractor.pixels_processed == foa_only.pixels_processed + anchor.pixels


@pytest.mark.parametrize(
    "image",
    [
        np.zeros((48, 64, 3), np.float32),
        np.zeros((48, 64, 4), np.uint8),
        np.zeros((2, 48, 64, 3), np.uint8),
        np.zeros((0, 64), np.uint8),
        [[0, 1], [2, 3]],
    ],
)
def test_a_bad_image_raises_a_clear_error(references, image):
    with pytest.raises(ValueError, match="an anchor needs"):
        registered_anchor(image, references)
    with pytest.raises(ValueError, match="an anchor needs"):
        find_anchor(image)


def test_bad_references_and_settings_are_refused(references):
    with pytest.raises(ValueError, match="N x 128 descriptors"):
        AnchorReferences([np.zeros((3, 2), np.float32)], [np.zeros((3, 64), np.float32)], [(0, 0)])
    with pytest.raises(ValueError, match="as many"):
        AnchorReferences([], [], [(0.0, 0.0)])
    with pytest.raises(ValueError, match="anchor_kind"):
        AgentConfig(anchor_kind="centroid")
    loaded = AnchorReferences.from_dict(references.to_dict())
    assert loaded.anchors == references.anchors
    assert all(np.array_equal(a, b) for a, b in zip(loaded.descriptors, references.descriptors, strict=True))


def test_a_registered_anchored_agent_learns_saves_and_loads(textured_images, tmp_path):
    env = VisualGridworldEnv(images=textured_images)
    agent = SaccadeTreeAgent(
        seed=3, max_episodes=20, max_iterations=3, saccade_frame="anchored",
        anchor_kind="registered",
    ).learn(env)
    assert len(agent.anchor_references_) >= 1
    assert agent.extractor_.anchor_references is agent.anchor_references_
    loaded = SaccadeTreeAgent.load(agent.save(tmp_path / "model.json"))
    assert loaded.anchor_references_.anchors == agent.anchor_references_.anchors
    for cell in env.free_cells():
        image = env.cell_image(cell)
        agent.begin_episode()
        loaded.begin_episode()
        mine, theirs = agent.decide(image), loaded.decide(image)
        assert mine[1] == theirs[1] and mine[0].scanpath == theirs[0].scanpath
        anchor = registered_anchor(image, agent.anchor_references_)
        assert agent.extractor_.anchor(image) == anchor


def test_a_view_that_would_carry_the_anchor_out_of_the_image_is_a_reference_of_its_own(scenes):
    camera = scenes[0]
    anchor = find_anchor(camera)
    shifted, matrix = view(camera, 0.0, 1.0, (-(anchor.x + 40), 0.0))  # the anchor goes off the left
    assert moved(matrix, (anchor.x, anchor.y))[0] < 0
    references = AnchorReferences.from_images([camera, shifted])
    assert len(references) == 2
    found = registered_anchor(shifted, references)
    assert 0 <= found.x < SIZE[0] and 0 <= found.y < SIZE[1]


def test_a_grey_image_registers_too(scenes):
    grey = [cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) for image in scenes[:2]]
    references = AnchorReferences.from_images(grey)
    transformed, matrix = view(grey[1], *TRANSFORMS[1])
    before, after = registered_anchor(grey[1], references), registered_anchor(transformed, references)
    assert np.hypot(*(moved(matrix, (before.x, before.y)) - (after.x, after.y))) <= 5.0
