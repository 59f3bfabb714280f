"""The word at a FOA: local crops only, f1/f2, EMPTY, the codebook, and bad input."""

import cv2
import numpy as np
import pytest

from learner.codebook import Codebook
from learner.foa import FoaExtractor


@pytest.fixture
def codebook(textured_images):
    return Codebook(n_codewords=5, seed=0).fit(textured_images)


def test_codebook_is_deterministic_and_round_trips(textured_images, codebook):
    again = Codebook(n_codewords=5, seed=0).fit(textured_images)
    np.testing.assert_array_equal(again.centers_, codebook.centers_)
    restored = Codebook.from_dict(codebook.to_dict())
    np.testing.assert_array_equal(restored.centers_, codebook.centers_)


def test_codebook_errors_name_the_problem():
    with pytest.raises(ValueError, match="n_codewords"):
        Codebook(n_codewords=0)
    with pytest.raises(ValueError, match="fewer than"):
        Codebook(n_codewords=5).fit([np.zeros((32, 32, 3), np.uint8)])


def test_blank_foa_reads_empty(codebook):
    extractor = FoaExtractor(codebook, radius=10)
    assert extractor.word(np.zeros((64, 64, 3), np.uint8), 32, 32) == codebook.empty


def test_only_the_crop_is_processed(textured_images, codebook):
    image = np.tile(textured_images[0], (4, 4, 1))  # 256 x 256
    extractor = FoaExtractor(codebook, radius=10, margin=8, cache_size=0)
    extractor.word(image, 100, 120)
    assert extractor.pixels_processed == (2 * 18 + 1) ** 2  # far below 256 * 256


def test_f1_and_f2_pick_nearest_and_strongest_keypoints(codebook):
    # A faint small blob at the centre and a strong large one off-centre, both inside r.
    image = np.full((80, 80, 3), 128, np.uint8)
    cv2.circle(image, (40, 40), 2, (140, 140, 140), -1)
    cv2.circle(image, (47, 40), 4, (0, 0, 0), -1)
    sift = cv2.SIFT_create()
    crop = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    keypoints, descriptors = sift.detectAndCompute(crop, None)
    inside = [i for i, k in enumerate(keypoints) if np.hypot(k.pt[0] - 40, k.pt[1] - 40) <= 12]
    assert len(inside) >= 2, "the test image must have two keypoints in the FOA"
    nearest = min(inside, key=lambda i: np.hypot(keypoints[i].pt[0] - 40, keypoints[i].pt[1] - 40))
    strongest = max(inside, key=lambda i: keypoints[i].response)
    f1 = FoaExtractor(codebook, radius=12, extractor="f1", margin=30).word(image, 40, 40)
    f2 = FoaExtractor(codebook, radius=12, extractor="f2", margin=30).word(image, 40, 40)
    # with a margin this large the crop is the whole image, so the keypoints are the same
    assert f1 == int(codebook.predict(descriptors[nearest])[0])
    assert f2 == int(codebook.predict(descriptors[strongest])[0])


def test_cache_never_changes_a_word(textured_images, codebook):
    cached = FoaExtractor(codebook, radius=10)
    uncached = FoaExtractor(codebook, radius=10, cache_size=0)
    for image in textured_images[:4]:
        key = cached.image_key(image)
        for x, y in [(12, 12), (30, 40), (50, 20)]:
            first = cached.word(image, x, y, key)
            assert cached.word(image, x, y, key) == first == uncached.word(image, x, y)
    assert cached.cache_hits == 12


def test_bad_configurations_raise_errors_that_name_the_value(codebook):
    with pytest.raises(ValueError, match="radius must be a positive"):
        FoaExtractor(codebook, radius=0)
    with pytest.raises(ValueError, match="extractor must be one of"):
        FoaExtractor(codebook, radius=5, extractor="f3")
    with pytest.raises(ValueError, match="cannot fit"):
        FoaExtractor(codebook, radius=40).check_image(np.zeros((64, 64, 3), np.uint8))
    with pytest.raises(ValueError, match="uint8"):
        FoaExtractor(codebook, radius=5).check_image(np.zeros((64, 64, 3), np.float32))


def test_margin_benchmark_reference_is_the_uncropped_word(textured_images, codebook):
    # benchmarks/foa_margin.py scores a margin against the word of a full-image SIFT pass;
    # with a margin that covers the whole image the extractor must give exactly that word.
    from benchmarks.foa_margin import RADIUS, full_image_word

    image = textured_images[3]
    keypoints, descriptors = cv2.SIFT_create().detectAndCompute(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), None)
    whole = FoaExtractor(codebook, radius=RADIUS, margin=max(image.shape), cache_size=0)
    words = []
    for x in range(RADIUS, image.shape[1] - RADIUS, 9):
        for y in range(RADIUS, image.shape[0] - RADIUS, 9):
            word = full_image_word(codebook, keypoints, descriptors, x, y)
            assert whole.word(image, x, y) == word
            words.append(word)
    assert len(set(words)) > 2
