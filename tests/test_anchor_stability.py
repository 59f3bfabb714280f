"""benchmarks/anchor_stability.py: the anchor's stability under the Fig. 7 views is measured
on the very views the gridworld shows, against the original's anchor carried through."""

import cv2
import numpy as np
import pytest

from benchmarks import anchor_stability
from learner.anchor import find_anchor
from sim.image_sources import load_source_images
from sim.scenes import load_scene, view_transforms


def test_the_measured_views_are_the_gridworlds():
    image, views = anchor_stability.scene_views(1)
    assert len(views) == len(anchor_stability.IMAGE_SEEDS) * anchor_stability.VIEWS_PER_SEED
    for seed in anchor_stability.IMAGE_SEEDS:
        shown = load_source_images("scenes", [1], image_seed=seed)[0]
        start = seed * anchor_stability.VIEWS_PER_SEED
        for k, view in enumerate(shown):
            assert np.array_equal(views[start + k][0], view)


def test_a_view_transform_carries_a_point_to_its_content():
    image = load_scene("chelsea", (160, 120))
    (matrix,) = view_transforms((160, 120), 1, np.random.default_rng(3))
    view = cv2.warpAffine(image, matrix, (160, 120), borderMode=cv2.BORDER_REFLECT)
    anchor = find_anchor(image)
    x, y = np.round(anchor_stability.carried(matrix, anchor)).astype(int)
    assert np.abs(view[y, x].astype(int) - image[round(anchor.y), round(anchor.x)]).max() <= 40
    assert anchor_stability.carried(np.eye(2, 3), anchor) == pytest.approx([anchor.x, anchor.y])


def test_the_maximum_holds_on_one_dominant_object_and_the_bound_is_above_it():
    summary = anchor_stability.measure(n_scenes=2)  # astronaut, chelsea
    maximum, bound = summary["maximum"], summary[f"best of top {anchor_stability.BOUND_PEAKS}"]
    for scene in ("astronaut", "chelsea"):
        offs = np.array(maximum["distances"][scene])
        assert len(offs) == 10 and np.mean(offs <= 25) >= 0.9, offs
        assert np.mean(np.array(bound["distances"][scene]) <= 25) >= np.mean(offs <= 25)
    assert maximum["pixels"] == 80 * 60
    assert summary["re-identified"]["pixels"] > maximum["pixels"]
    assert anchor_stability.shares([0.0, 20.0, 60.0, 30.0]) == " 25 /  50 /  25"
