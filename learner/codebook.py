"""The visual codebook of paper section II.A.

SIFT descriptors (OpenCV ``cv2.SIFT_create``) of a random sample of training
images ``Q`` are clustered with k-means into ``|T|`` codewords. This is the one
place where whole images go through SIFT, once, before learning; decisions
never do (see :mod:`learner.foa`). The codebook is part of the saved model.
"""

from __future__ import annotations

from collections.abc import Iterable

import cv2
import numpy as np
from sklearn.cluster import KMeans
from threadpoolctl import threadpool_limits

SIFT_DESCRIPTOR_SIZE = 128


def to_gray(image: np.ndarray) -> np.ndarray:
    """Return ``image`` as a contiguous 2-D uint8 array (RGB or grey input)."""
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise ValueError(f"images must be uint8, got dtype {image.dtype}")
    if image.ndim == 2:
        return np.ascontiguousarray(image)
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    if image.ndim == 3 and image.shape[2] == 1:
        return np.ascontiguousarray(image[:, :, 0])
    raise ValueError(f"images must be H x W or H x W x 3, got shape {image.shape}")


class Codebook:
    """k-means clusters of SIFT descriptors: ``T = {tau_1, ..., tau_|T|}``.

    Parameters
    ----------
    n_codewords : int
        ``|T|``, the number of clusters. The word ``n_codewords`` itself is
        reserved for ``EMPTY`` (no keypoint in the FOA; trees test it like any other word).
    max_descriptors : int
        Descriptors are subsampled to at most this many before clustering.
    seed : int
        Seeds the subsampling and k-means, so the same images give the same codebook.
    """

    def __init__(self, n_codewords: int = 5, max_descriptors: int = 20000, seed: int = 0):
        if int(n_codewords) != n_codewords or n_codewords < 1:
            raise ValueError(f"n_codewords must be a whole number >= 1, got {n_codewords!r}")
        if max_descriptors < n_codewords:
            raise ValueError(
                f"max_descriptors must be at least n_codewords={n_codewords}, got {max_descriptors!r}"
            )
        self.n_codewords = int(n_codewords)
        self.max_descriptors = int(max_descriptors)
        self.seed = int(seed)
        self.centers_: np.ndarray | None = None

    @property
    def empty(self) -> int:
        """The EMPTY word: no keypoint lies inside the FOA."""
        return self.n_codewords

    def fit(self, images: Iterable[np.ndarray]) -> Codebook:
        """Cluster the SIFT descriptors of ``images`` (the sample ``Q``) into codewords."""
        sift = cv2.SIFT_create()
        blocks = []
        for image in images:
            _, descriptors = sift.detectAndCompute(to_gray(image), None)
            if descriptors is not None:
                blocks.append(descriptors)
        descriptors = np.concatenate(blocks) if blocks else np.empty((0, SIFT_DESCRIPTOR_SIZE))
        if len(descriptors) < self.n_codewords:
            raise ValueError(
                f"the codebook images gave {len(descriptors)} SIFT descriptors, fewer than "
                f"n_codewords={self.n_codewords}; use more (or more textured) images or fewer codewords"
            )
        rng = np.random.default_rng(self.seed)
        if len(descriptors) > self.max_descriptors:
            descriptors = descriptors[
                rng.choice(len(descriptors), self.max_descriptors, replace=False)
            ]
        kmeans = KMeans(n_clusters=self.n_codewords, n_init=4, random_state=self.seed)
        # One BLAS thread: on 2 shared cores the thread pool's start-up cost more than the fit
        # itself (docs/performance.md), and a fixed thread count keeps the sums in one order.
        with threadpool_limits(limits=1):
            kmeans.fit(descriptors.astype(np.float64))
        self.centers_ = kmeans.cluster_centers_.astype(np.float32)
        self._center_norms = np.einsum("ij,ij->i", self.centers_, self.centers_)
        return self

    def predict(self, descriptors: np.ndarray) -> np.ndarray:
        """Nearest codeword of each descriptor (eq. 1's ``argmin_j ||SIFT - tau_j||``)."""
        if self.centers_ is None:
            raise RuntimeError("the codebook is not fitted: call fit(images) first")
        descriptors = np.asarray(descriptors, dtype=np.float32).reshape(-1, SIFT_DESCRIPTOR_SIZE)
        # ||d - c||^2 = ||d||^2 - 2 d.c + ||c||^2; ||d||^2 does not change the argmin.
        distances = self._center_norms[None, :] - 2.0 * descriptors @ self.centers_.T
        return np.argmin(distances, axis=1)

    def to_dict(self) -> dict:
        """JSON-ready form; ``from_dict`` restores it exactly."""
        if self.centers_ is None:
            raise RuntimeError("the codebook is not fitted: nothing to save")
        return {
            "n_codewords": self.n_codewords,
            "max_descriptors": self.max_descriptors,
            "seed": self.seed,
            "centers": self.centers_.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> Codebook:
        codebook = cls(data["n_codewords"], data["max_descriptors"], data["seed"])
        centers = np.asarray(data["centers"], dtype=np.float32)
        if centers.shape != (codebook.n_codewords, SIFT_DESCRIPTOR_SIZE):
            raise ValueError(
                f"codebook centers must have shape ({codebook.n_codewords}, {SIFT_DESCRIPTOR_SIZE}), "
                f"got {centers.shape}"
            )
        codebook.centers_ = centers
        codebook._center_norms = np.einsum("ij,ij->i", centers, centers)
        return codebook
