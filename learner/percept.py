"""What one decision sees: an image and the recent history, read lazily.

A :class:`Percept` answers the tests of the tree (``test.read(percept)``) and
memoises every word it reads, so that traversal and memory gathering at the
same decision never look twice at the same FOA. Anchored saccades
(:class:`learner.tree.AnchoredSaccadeTest`) share one anchor per image, found on
the first such test and counted once in the extractor's cost counters.
"""

from __future__ import annotations

import numpy as np

from learner.anchor import Anchor
from learner.foa import FoaExtractor, valid_centre_ranges
from learner.history import History


class Percept:
    """One image plus the history at the moment of a decision."""

    def __init__(
        self, image: np.ndarray, extractor: FoaExtractor, history: History, readings=None
    ):
        self.image = image
        self.readings = readings
        self.extractor = extractor
        self.history = history
        self._words: dict[tuple[int, int], int] = {}
        self._key: tuple | None = None
        self._bag: frozenset[int] | None = None
        self._anchors: dict[bool, Anchor] = {}

    @property
    def key(self) -> tuple | None:
        if self._key is None and self.extractor.cache_size:
            self._key = self.extractor.image_key(self.image)
        return self._key

    def reading(self, index: int) -> float:
        """Entry ``index`` of the observation's sensor vector (``AgentConfig.sensor_key``)."""
        if self.readings is None or not 0 <= index < len(self.readings):
            raise ValueError(
                f"a sensor test reads entry {index}, the observation's sensor vector has "
                f"{0 if self.readings is None else len(self.readings)}; check sensor_key"
            )
        return self.readings[index]

    def word(self, x: int, y: int) -> int:
        """The codeword at the FOA centred at ``(x, y)``."""
        word = self._words.get((x, y))
        if word is None:
            word = self._words[(x, y)] = self.extractor.word(self.image, x, y, self.key)
        return word

    def read_all(self, points) -> None:
        """Read the words at every FOA centre of ``points`` now, in one batch
        (:meth:`learner.foa.FoaExtractor.words`): a fitted tree's grid, read at every decision."""
        missing = [point for point in points if point not in self._words]
        if missing:
            read = self.extractor.words(self.image, missing, self.key)
            self._words.update(zip(missing, read, strict=True))

    def words_at(self, points) -> list[int]:
        """The words at the FOA centres ``points``, in order (read in one batch where missing)."""
        self.read_all(points)
        return [self._words[point] for point in points]

    def anchor(self, similarity: bool = False) -> Anchor:
        """The image's salient anchor (with its scale and orientation when ``similarity``)."""
        anchor = self._anchors.get(similarity)
        if anchor is None:
            anchor = self._anchors[similarity] = self.extractor.anchor(
                self.image, similarity, self.key
            )
        return anchor

    def anchored_centre(self, dx: int, dy: int, similarity: bool = False) -> tuple[int, int]:
        """The FOA centre at offset ``(dx, dy)`` from the anchor, kept inside the image."""
        height, width = self.image.shape[:2]
        xs, ys = valid_centre_ranges(width, height, self.extractor.radius)
        return self.anchor(similarity).place(dx, dy, xs, ys)

    def bag_of_words(self) -> frozenset[int]:
        """Every codeword anywhere in the image (RLVC's full-image pass; Saccade-Tree never calls it)."""
        if self._bag is None:
            self._bag = self.extractor.bag_of_words(self.image, self.key)
        return self._bag
