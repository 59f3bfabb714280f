"""The word at a focus of attention (paper eq. 1; choices in docs/algorithm.md, 'Perception').

A FOA is a circle of radius ``r`` centred at pixel ``(x, y)`` (x right, y
down). Its word is computed **locally**: the FOA is cropped with the margin SIFT
needs, keypoints are detected in the crop only, those whose centre lies within
``r`` of the FOA centre are kept, and one is chosen:

- ``f1`` ("nearest"): the keypoint nearest the FOA centre;
- ``f2`` ("strongest"): the keypoint with the largest detector response, our
  reading of the paper's "highest magnitude".

Its descriptor maps to the nearest codeword; with no keypoint in the FOA the
word is ``EMPTY`` (``n_codewords``). The e-puck's default is the third word,

- ``colour``: the colour word of :mod:`learner.colour` (mean colour and lightness
  spread of the FOA disc, never EMPTY), for renders where keypoints are scarce;
- ``colour-gradient``: the same disc's colour joined with a histogram of its
  gradient orientations and its mean gradient magnitude (:mod:`learner.colour`),
  so texture as well as colour tells words apart.

The cost is O(pi r^2) pixels per FOA, never a full-image pass (section IV).
Anchored saccades add one anchor per image (:mod:`learner.anchor`: a saliency map
on a sparse sample of the pixels, or the SIFT keypoints of a sample registered to
references), counted in the same counters.
"""

from __future__ import annotations

import time
import zlib
from collections import OrderedDict

import cv2
import numpy as np

from learner.anchor import Anchor, AnchorReferences, find_anchor, registered_anchor
from learner.codebook import Codebook, to_gray
from learner.colour import ColourCodebook

KEYPOINT_EXTRACTORS = ("f1", "f2")
COLOUR_EXTRACTORS = ("colour", "colour-gradient")
EXTRACTORS = (*KEYPOINT_EXTRACTORS, *COLOUR_EXTRACTORS)


def make_codebook(config) -> Codebook | ColourCodebook:
    """The unfitted codebook the ``extractor`` of an :class:`AgentConfig` reads words from."""
    if config.extractor in COLOUR_EXTRACTORS:
        gradient = config.extractor == "colour-gradient"
        return ColourCodebook(config.n_codewords, config.radius, seed=config.seed, gradient=gradient)
    return Codebook(config.n_codewords, config.codebook_max_descriptors, config.seed)


def codebook_from_dict(data: dict) -> Codebook | ColourCodebook:
    """Inverse of ``codebook.to_dict()`` for either kind (models saved before colour words are SIFT)."""
    kind = data.get("kind", "sift")
    if kind == ColourCodebook.kind:
        return ColourCodebook.from_dict(data)
    if kind == "sift":
        return Codebook.from_dict(data)
    raise ValueError(f"unknown codebook kind {kind!r}; known kinds are 'sift' and 'colour'")


def valid_centre_ranges(width: int, height: int, radius: int) -> tuple[range, range]:
    """Centres that keep the whole circle inside the image: ``r <= x < W - r``, ``r <= y < H - r``."""
    xs, ys = range(radius, width - radius), range(radius, height - radius)
    if len(xs) == 0 or len(ys) == 0:
        raise ValueError(
            f"a FOA of radius {radius} cannot fit a {width}x{height} image; "
            f"use a radius below {min(width, height) // 2}"
        )
    return xs, ys


class FoaExtractor:
    """Reads the codeword at a FOA, with a cache for images that recur.

    Parameters
    ----------
    codebook : Codebook
        The fitted codebook of section II.A.
    radius : int
        FOA radius ``r`` in pixels.
    extractor : {"f1", "f2", "colour", "colour-gradient"}
        Which keypoint inside the FOA gives the word (eq. 1), or the FOA's colour, or its
        colour and gradients (``codebook`` is then a :class:`learner.colour.ColourCodebook`
        fitted with ``gradient`` for ``colour-gradient``).
    margin : int
        Extra pixels cropped around the FOA so that SIFT can detect keypoints
        near the circle's edge (it ignores a border and needs a window).
    cache_size : int
        Words kept per (image content, FOA); 0 disables the cache. Words are a
        pure function of the pixels and the FOA, so the cache never changes a result.
    """

    def __init__(
        self,
        codebook: Codebook | ColourCodebook,
        radius: int,
        extractor: str = "f2",
        margin: int = 8,
        cache_size: int = 200_000,
        anchor_references: AnchorReferences | None = None,
    ):
        if int(radius) != radius or radius <= 0:
            raise ValueError(f"radius must be a positive whole number of pixels, got {radius!r}")
        if extractor not in EXTRACTORS:
            raise ValueError(f"extractor must be one of {EXTRACTORS}, got {extractor!r}")
        if margin < 0:
            raise ValueError(f"margin must be >= 0, got {margin!r}")
        colour = extractor in COLOUR_EXTRACTORS
        if colour != isinstance(codebook, ColourCodebook):
            raise ValueError(
                f"extractor {extractor!r} needs a {'colour' if colour else 'SIFT'} "
                f"codebook, got a {type(codebook).__name__}"
            )
        if colour and codebook.gradient != (extractor == "colour-gradient"):
            raise ValueError(
                f"extractor {extractor!r} needs a colour codebook "
                f"{'with' if extractor == 'colour-gradient' else 'without'} gradient features"
            )
        if colour and codebook.radius != int(radius):
            raise ValueError(
                f"the colour codebook was fitted on FOAs of radius {codebook.radius}, not {radius}"
            )
        self.codebook = codebook
        self.radius = int(radius)
        self.extractor = extractor
        self.margin = int(margin)
        self.cache_size = int(cache_size)
        self.anchor_references = anchor_references
        """References of the registered anchor (None: anchors are saliency maxima)."""
        self._sift = cv2.SIFT_create()
        self._cache: OrderedDict = OrderedDict()
        self.reset_counters()

    def reset_counters(self) -> None:
        """Zero the counters (extractions run, pixels processed, seconds, cache hits, words
        read and how many of them were EMPTY, anchors found). Pixels and seconds include
        the anchors'."""
        self.n_extractions = 0
        self.pixels_processed = 0
        self.seconds = 0.0
        self.cache_hits = 0
        self.words_read = 0
        self.empty_words = 0
        self.n_anchors = 0

    @staticmethod
    def image_key(image: np.ndarray) -> tuple:
        """The cache's key for the image's content: its shape and two independent checksums.

        Python's keyed 64-bit ``hash`` of the bytes (SipHash, with a random key per
        process) and CRC-32: two different images share a key with probability
        about 2^-96, and the pair costs less than half a BLAKE2b digest, which
        was the largest single cost of ``learn()`` on the gridworld (docs/performance.md).
        """
        data = image.tobytes()
        return image.shape, hash(data), zlib.crc32(data)

    def check_image(self, image: np.ndarray) -> None:
        """Raise ``ValueError`` naming the problem when ``image`` cannot be read."""
        if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
            raise ValueError(
                f"images must be uint8 numpy arrays, got {type(image).__name__} "
                f"of dtype {getattr(image, 'dtype', None)}"
            )
        if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (1, 3)):
            raise ValueError(f"images must be H x W or H x W x 3, got shape {image.shape}")
        valid_centre_ranges(image.shape[1], image.shape[0], self.radius)

    def word(self, image: np.ndarray, x: int, y: int, key: tuple | None = None) -> int:
        """The codeword at the FOA centred at ``(x, y)`` of ``image`` (EMPTY if no keypoint)."""
        return self.words(image, [(x, y)], key)[0]

    def words(self, image: np.ndarray, points, key: tuple | None = None) -> list[int]:
        """The codewords at the FOAs centred at each of ``points`` of ``image``: the cached
        ones looked up, the others computed together (colour words in one batch,
        :func:`learner.colour.colour_features_at`; the same words as one at a time)."""
        cached = self.cache_size and key is not None
        found = {}
        for point in points:
            word = self._cache.get((key, *point)) if cached else None
            if word is not None:
                self.cache_hits += 1
                found[point] = word
        missing = [point for point in dict.fromkeys(points) if point not in found]
        if missing:
            started = time.perf_counter()
            computed = self._compute(image, missing)
            self.seconds += time.perf_counter() - started
            for point, word in zip(missing, computed, strict=True):
                found[point] = word
                if cached:
                    self._remember((key, *point), word)
        read = [found[point] for point in points]
        self.words_read += len(read)
        self.empty_words += read.count(self.codebook.empty)
        return read

    def anchor(
        self, image: np.ndarray, similarity: bool = False, key: tuple | None = None
    ) -> Anchor:
        """The anchor of ``image``, its pixels and seconds counted in the cost counters: its
        saliency maximum (:func:`learner.anchor.find_anchor`), or with
        :attr:`anchor_references` set the registered anchor
        (:func:`learner.anchor.registered_anchor`)."""
        if self.cache_size and key is not None:
            cached = self._cache.get((key, "anchor", similarity))
            if cached is not None:
                self.cache_hits += 1
                return cached
        started = time.perf_counter()
        if self.anchor_references is None:
            anchor = find_anchor(image, similarity)
        else:
            anchor = registered_anchor(image, self.anchor_references, similarity)
        self.seconds += time.perf_counter() - started
        self.n_anchors += 1
        self.pixels_processed += anchor.pixels
        if self.cache_size and key is not None:
            self._remember((key, "anchor", similarity), anchor)
        return anchor

    def bag_of_words(self, image: np.ndarray, key: tuple | None = None) -> frozenset[int]:
        """Every codeword that occurs anywhere in ``image``: a full-image SIFT pass.

        This is the RLVC baseline's perception (:mod:`learner.rlvc`), counted in
        the same cost counters; Saccade-Tree never calls it.
        """
        if self.cache_size and key is not None:
            cached = self._cache.get((key, "bag"))
            if cached is not None:
                self.cache_hits += 1
                return cached
        started = time.perf_counter()
        gray = to_gray(image)
        _, descriptors = self._sift.detectAndCompute(gray, None)
        words = () if descriptors is None else self.codebook.predict(descriptors)
        bag = frozenset(int(w) for w in words)
        self.seconds += time.perf_counter() - started
        self.n_extractions += 1
        self.pixels_processed += gray.size
        if self.cache_size and key is not None:
            self._remember((key, "bag"), bag)
        return bag

    def _remember(self, key, value) -> None:
        self._cache[key] = value
        if len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)

    def _compute(self, image: np.ndarray, points: list) -> list[int]:
        if self.extractor in COLOUR_EXTRACTORS:
            self.n_extractions += len(points)
            self.pixels_processed += self.codebook.mask.size * len(points)
            return [int(w) for w in self.codebook.predict(self.codebook.features_at(image, points))]
        return [self._keypoint_word(image, x, y) for x, y in points]

    def _keypoint_word(self, image: np.ndarray, x: int, y: int) -> int:
        """Eq. 1: the codeword of the FOA's nearest (f1) or strongest (f2) SIFT keypoint."""
        height, width = image.shape[:2]
        reach = self.radius + self.margin
        x0, y0 = max(0, x - reach), max(0, y - reach)
        x1, y1 = min(width, x + reach + 1), min(height, y + reach + 1)
        crop = image[y0:y1, x0:x1]
        if crop.ndim == 3:
            crop = cv2.cvtColor(crop, cv2.COLOR_RGB2GRAY) if crop.shape[2] == 3 else crop[:, :, 0]
        self.n_extractions += 1
        self.pixels_processed += crop.shape[0] * crop.shape[1]
        keypoints, descriptors = self._sift.detectAndCompute(np.ascontiguousarray(crop), None)
        if not keypoints:
            return self.codebook.empty
        points = np.array([kp.pt for kp in keypoints], dtype=np.float64)
        offsets = points - (x - x0, y - y0)
        distances = np.hypot(offsets[:, 0], offsets[:, 1])
        inside = np.flatnonzero(distances <= self.radius)
        if inside.size == 0:
            return self.codebook.empty
        if self.extractor == "f1":
            chosen = inside[np.argmin(distances[inside])]
        else:
            responses = np.array([keypoints[i].response for i in inside])
            chosen = inside[np.argmax(responses)]
        return int(self.codebook.predict(descriptors[chosen])[0])
