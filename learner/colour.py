"""Colour words: what a FOA's pixels look like, for scenes where keypoints are scarce.

The paper's word (eq. 1) is the codeword of one SIFT keypoint inside the FOA. On
the e-puck's 320x240 renders most FOAs of radius 10 hold no keypoint at all
(docs/epuck.md: 77 % EMPTY), and the ones that do change with every small turn.
A colour word summarises the whole FOA disc instead, and is never EMPTY:

    phi(FOA) = (mean L*, mean a*, mean b*, std L*) over the disc's pixels (CIE L*a*b*),

standardised per component and mapped to the nearest of ``|T|`` k-means centres
fitted on discs sampled from the codebook images (the sample ``Q`` of section
II.A). It stays local: ``pi r^2`` pixels a FOA, never a full-image pass. The
mean colour tells the goal's yellow from the obstacle's blue, a wall's photo and
the grey gravel floor; the spread of lightness tells texture from a flat face.

The joint colour and gradient word (``gradient=True``, extractor
``colour-gradient``) appends a description of the disc's edges to ``phi``:

    psi(FOA) = (h_1 .. h_8, mean |grad L*|),

``h_k`` the magnitude-weighted histogram of the unsigned orientations of the
gradient of L* (8 bins of 22.5 degrees, as a HOG cell's, Dalal and Triggs 2005),
divided by the disc's total gradient magnitude plus one L* unit a pixel (so that
a flat disc's faint gradients give a histogram near zero, not a random one).
The gradient is a 3x3 Sobel of the same ``(2r+1)^2`` crop (scaled to L* units a
pixel, borders reflected inside the crop): still local. Two discs of the same
mean colour, one striped and one flat, then read different words.
"""

from __future__ import annotations

from collections.abc import Iterable

import cv2
import numpy as np
from sklearn.cluster import KMeans
from threadpoolctl import threadpool_limits

N_FEATURES = 4
"""Components of ``phi``: mean L*, a*, b* and the standard deviation of L*."""
N_ORIENTATIONS = 8
"""Bins of ``psi``'s histogram of unsigned gradient orientations (22.5 degrees each)."""
N_GRADIENT_FEATURES = N_ORIENTATIONS + 1
"""Components of ``psi``: the orientation histogram and the mean gradient magnitude."""


def disc_mask(radius: int) -> np.ndarray:
    """Boolean (2r+1) x (2r+1) mask of the pixels within ``radius`` of the centre."""
    offsets = np.arange(-radius, radius + 1)
    return offsets[None, :] ** 2 + offsets[:, None] ** 2 <= radius * radius


def gradient_features(lightness: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``psi`` of a FOA from its ``(2r+1)^2`` crop of 8-bit L*; ``mask`` is :func:`disc_mask`."""
    gx = cv2.Sobel(lightness, cv2.CV_32F, 1, 0, ksize=3)[mask] / 8  # L* units a pixel
    gy = cv2.Sobel(lightness, cv2.CV_32F, 0, 1, ksize=3)[mask] / 8
    magnitude = np.hypot(gx, gy)
    angle = np.arctan2(gy, gx) % np.pi  # unsigned: a dark-to-light edge is a light-to-dark one
    bins = np.minimum((angle * (N_ORIENTATIONS / np.pi)).astype(np.int64), N_ORIENTATIONS - 1)
    histogram = np.bincount(bins, weights=magnitude, minlength=N_ORIENTATIONS)
    histogram /= magnitude.sum() + magnitude.size  # plus one L* unit a pixel: flat -> near 0
    return np.array([*histogram, magnitude.mean()], dtype=np.float32)


def disc_means_and_spreads(lab_crops, mask: np.ndarray) -> np.ndarray:
    """``(mean L*, mean a*, mean b*, std L*)`` over the ``mask`` pixels of each 8-bit L*a*b*
    crop of ``lab_crops`` (``(2r+1) x (2r+1) x 3`` each), one float32 row each.

    One ``cv2.meanStdDev`` a crop with the disc as its mask: compiled code that sums the
    8-bit values and their squares in double precision (the mean exact before its rounding
    to float32, the spread the population standard deviation), so a FOA's word costs a few
    microseconds on a robot's core (docs/performance.md, 'Decision cost')."""
    inside = mask.view(np.uint8)  # the bool mask's bytes are 0 and 1 already
    features = np.empty((len(lab_crops), N_FEATURES), dtype=np.float32)
    for row, crop in zip(features, lab_crops, strict=True):
        mean, spread = cv2.meanStdDev(crop, mask=inside)
        row[:3] = mean[:, 0]
        row[3] = spread[0, 0]
    return features


def colour_features(
    image: np.ndarray, x: int, y: int, mask: np.ndarray, gradient: bool = False
) -> np.ndarray:
    """``phi`` of the FOA centred at ``(x, y)``, followed by ``psi`` if ``gradient``; ``mask``
    is :func:`disc_mask` of its radius.

    The FOA must lie inside the image (``learner.foa.valid_centre_ranges``).
    """
    radius = mask.shape[0] // 2
    crop = image[y - radius : y + radius + 1, x - radius : x + radius + 1]
    return _features([_lab(crop)], mask, gradient)[0]


def colour_features_at(
    image: np.ndarray, points, mask: np.ndarray, gradient: bool = False
) -> np.ndarray:
    """:func:`colour_features` of the FOAs centred at each of ``points``, one row each, in one
    batch: the same numbers, from one L*a*b* conversion of the box around all the FOAs (the
    conversion is per pixel, so a FOA's numbers do not depend on what else is read). The 48
    FOAs of a fitted tree's grid cost one pass over the image instead of 48 crops'
    (docs/performance.md, 'Fitted trees')."""
    radius = mask.shape[0] // 2
    if len(points) == 1:  # what a decision reads: one crop is cheaper than the box's code
        return colour_features(image, *points[0], mask, gradient)[None]
    xs, ys = np.asarray(points).T
    left, top = int(xs.min()) - radius, int(ys.min()) - radius
    lab = _lab(image[top : int(ys.max()) + radius + 1, left : int(xs.max()) + radius + 1])
    side = 2 * radius + 1
    corners = zip(xs - radius - left, ys - radius - top, strict=True)  # crops' top left in the box
    return _features([lab[y : y + side, x : x + side] for x, y in corners], mask, gradient)


def _lab(pixels: np.ndarray) -> np.ndarray:
    """The 8-bit L*a*b* of an RGB or grey region."""
    if pixels.ndim == 2 or pixels.shape[2] == 1:
        grey = np.ascontiguousarray(pixels.reshape(pixels.shape[:2]))
        pixels = cv2.cvtColor(grey, cv2.COLOR_GRAY2RGB)
    return cv2.cvtColor(np.ascontiguousarray(pixels), cv2.COLOR_RGB2LAB)


def _features(lab_crops: list, mask: np.ndarray, gradient: bool) -> np.ndarray:
    colour = disc_means_and_spreads(lab_crops, mask)
    if not gradient:
        return colour
    edges = [gradient_features(np.ascontiguousarray(crop[:, :, 0]), mask) for crop in lab_crops]
    return np.column_stack([colour, np.asarray(edges, dtype=np.float32)])


class ColourCodebook:
    """k-means centres of FOA colour features ``phi`` (and ``psi`` if ``gradient``): ``|T|`` words.

    Parameters
    ----------
    n_codewords : int
        ``|T|``. The value ``n_codewords`` (EMPTY for keypoint words) never occurs:
        every disc has a colour.
    radius : int
        FOA radius ``r``: the codebook is fitted on discs of the size it will read.
    samples_per_image : int
        Disc centres drawn uniformly per codebook image.
    seed : int
        Seeds the disc sample and k-means.
    gradient : bool
        Append ``psi``, the disc's gradient orientations and magnitude, to ``phi``: the
        joint colour and gradient word (extractor ``colour-gradient``).
    """

    kind = "colour"

    def __init__(
        self,
        n_codewords: int = 8,
        radius: int = 10,
        samples_per_image: int = 40,
        seed: int = 0,
        gradient: bool = False,
    ):
        if int(n_codewords) != n_codewords or n_codewords < 1:
            raise ValueError(f"n_codewords must be a whole number >= 1, got {n_codewords!r}")
        if int(radius) != radius or radius < 1:
            raise ValueError(f"radius must be a whole number >= 1, got {radius!r}")
        self.n_codewords = int(n_codewords)
        self.radius = int(radius)
        self.samples_per_image = int(samples_per_image)
        self.seed = int(seed)
        self.gradient = bool(gradient)
        self.n_features = N_FEATURES + N_GRADIENT_FEATURES * self.gradient
        self.mask = disc_mask(self.radius)
        self.centers_: np.ndarray | None = None
        self.scale_: np.ndarray | None = None

    @property
    def empty(self) -> int:
        """The EMPTY value of the shared word alphabet; colour words never take it."""
        return self.n_codewords

    def features(self, image: np.ndarray, x: int, y: int) -> np.ndarray:
        return colour_features(image, x, y, self.mask, self.gradient)

    def features_at(self, image: np.ndarray, points) -> np.ndarray:
        """The features of the FOAs centred at ``points``, one row each, in one batch."""
        return colour_features_at(image, points, self.mask, self.gradient)

    def fit(self, images: Iterable[np.ndarray]) -> ColourCodebook:
        """Cluster ``phi`` of discs drawn uniformly over ``images`` into ``n_codewords`` words."""
        rng = np.random.default_rng(self.seed)
        r = self.radius
        samples = []
        for image in images:
            height, width = image.shape[:2]
            if width <= 2 * r or height <= 2 * r:
                raise ValueError(f"a FOA of radius {r} cannot fit a {width}x{height} image")
            for _ in range(self.samples_per_image):
                x, y = int(rng.integers(r, width - r)), int(rng.integers(r, height - r))
                samples.append(self.features(image, x, y))
        if len(samples) < self.n_codewords:
            raise ValueError(
                f"the codebook images gave {len(samples)} FOA samples, fewer than "
                f"n_codewords={self.n_codewords}; use more codebook images"
            )
        samples = np.asarray(samples, dtype=np.float64)
        self.scale_ = (samples.std(axis=0) + 1e-6).astype(np.float32)
        kmeans = KMeans(n_clusters=self.n_codewords, n_init=4, random_state=self.seed)
        with threadpool_limits(limits=1):  # as learner.codebook: one thread, one order of sums
            kmeans.fit(samples / self.scale_)
        self.centers_ = kmeans.cluster_centers_.astype(np.float32)
        return self

    def predict(self, features: np.ndarray) -> np.ndarray:
        """Nearest centre of each row of standardised ``features``."""
        if self.centers_ is None:
            raise RuntimeError("the colour codebook is not fitted: call fit(images) first")
        scaled = np.asarray(features, dtype=np.float32).reshape(-1, self.n_features) / self.scale_
        distances = ((scaled[:, None, :] - self.centers_[None, :, :]) ** 2).sum(axis=2)
        return np.argmin(distances, axis=1)

    def to_dict(self) -> dict:
        if self.centers_ is None:
            raise RuntimeError("the colour codebook is not fitted: nothing to save")
        return {
            "kind": self.kind,
            "n_codewords": self.n_codewords,
            "radius": self.radius,
            "samples_per_image": self.samples_per_image,
            "seed": self.seed,
            "gradient": self.gradient,
            "centers": self.centers_.tolist(),
            "scale": self.scale_.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> ColourCodebook:
        codebook = cls(
            data["n_codewords"],
            data["radius"],
            data["samples_per_image"],
            data["seed"],
            data.get("gradient", False),  # models saved before gradient words are colour only
        )
        centers = np.asarray(data["centers"], dtype=np.float32)
        scale = np.asarray(data["scale"], dtype=np.float32)
        n = codebook.n_features
        if centers.shape != (codebook.n_codewords, n) or scale.shape != (n,):
            raise ValueError(
                f"colour codebook centers must have shape ({codebook.n_codewords}, {n}) "
                f"and scale ({n},), got {centers.shape} and {scale.shape}"
            )
        codebook.centers_, codebook.scale_ = centers, scale
        return codebook
