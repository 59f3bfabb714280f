"""Anchors for saccades: the image's most salient point (paper section V; docs/algorithm.md,
'Anchored saccades').

The paper traces Saccade-Tree's weak generalisation to saccades "initiated in a
coordinate frame locked to the image" and proposes a frame "relative to a stable
property, for example salient points" of the bottom-up saliency model of visual
attention (Itti and Koch). :func:`find_anchor` computes such a point cheaply:

1. the image is **sampled** every ``step`` pixels, ``step`` chosen so that the
   map is about :data:`MAP_SIZE` pixels across (8 at 640 x 480): only those
   pixels are read, 1/64 of a 640 x 480 image;
2. three channels, intensity ``(R + G + B) / 3`` and the colour opponencies
   ``R - G`` and ``B - (R + G) / 2`` (intensity only for grey images);
3. centre-surround differences ``|G(s) - G(4 s)|`` of Gaussians at the centre
   scales :data:`CENTRE_SIGMAS` (map pixels); each map is normalised with Itti's
   ``N(.)`` (scaled to [0, 1], times ``(1 - m)^2``, ``m`` the mean of its other
   local maxima), summed per channel, normalised again and summed;
4. the map is tapered to 0 over the outer :data:`BORDER_FRACTION` of each side
   (what enters there is content a transform brought in, or mirrored); the
   anchor is its maximum, refined to sub-pixel by a parabola through each axis
   and mapped back to full-resolution pixels. A featureless image anchors at its centre.

With ``similarity`` the anchor also gets a **scale** (the characteristic scale:
the sigma maximising the scale-normalised Laplacian ``|s^2 LoG|`` at the anchor,
over a quarter-octave ladder, relative to :data:`REFERENCE_SIGMA`, clipped to
:data:`SCALE_LIMITS`) and an **orientation** (the peak of a 36-bin histogram of
gradient angles weighted by magnitude and a Gaussian, as SIFT assigns its
orientations), both from a :data:`PATCH_HALF`-sample patch around the anchor
sampled every ``max(1, step // 4)`` pixels. An anchored FOA is then
``anchor + scale * R(angle) (dx, dy)``, otherwise ``anchor + (dx, dy)``.

What it reads is counted: :attr:`Anchor.pixels` (4 800 pixels at 640 x 480, or
9 025 with the similarity patch), against 13 689 for one FOA of ``r = 50`` and
307 200 for RLVC's full-image pass.

The ``registered`` anchor (:func:`registered_anchor`) re-identifies the scene instead of
trusting the maximum: SIFT keypoints (contrast threshold :data:`SIFT_CONTRAST`) of a sample
every ``keypoint_step`` pixels (about :data:`KEYPOINT_MAP_SIZE` samples across: 160 x 120 =
19 200 pixels read at 640 x 480),
matched by their descriptors (ratio test :data:`MATCH_RATIO`) against
:class:`AnchorReferences`, the keypoints of a few reference images, each with its own
anchor (its saliency maximum). The reference with the most RANSAC inliers of a similarity
transform (at least :data:`MIN_INLIERS`) gives the frame: its anchor carried through the
transform, and the transform's rotation and scale as the anchor's ``angle`` and ``scale``.
An image that matches no reference falls back to :func:`find_anchor` (4 800 pixels more).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from learner.codebook import to_gray

SACCADE_FRAMES = ("image", "anchored", "anchored-similarity")
"""Where saccades are placed: image-locked pixels (the paper), or offsets from the anchor,
translated only or also turned and scaled with it."""
MAP_SIZE = 80
"""The saliency map is about this many samples across its longer side."""
CENTRE_SIGMAS = (2.0, 4.0)
"""Centre scales of the centre-surround differences, in map pixels."""
SURROUND_RATIO = 4.0
"""Surround sigma over centre sigma."""
BORDER_FRACTION = 0.2
"""The map is tapered linearly to 0 over this fraction of the width (height) at each side."""
PATCH_HALF = 32
"""Half the side, in samples, of the patch the scale and orientation are measured on."""
SCALE_LADDER = tuple(2.0 ** (k / 4) for k in range(17))
"""Sigmas (patch samples, quarter octaves 1..16) searched for the characteristic scale."""
REFERENCE_SIGMA = 4.0
"""The characteristic sigma (patch samples) of scale 1."""
SCALE_LIMITS = (0.5, 2.0)
"""The anchor's scale is clipped into this range, so that offsets stay inside the image."""
ORIENTATION_BINS = 36
ANCHOR_KINDS = ("maximum", "registered")
"""What the anchor is: the saliency maximum (:func:`find_anchor`) or a reference's anchor carried
into the image by the keypoints it shares with it (:func:`registered_anchor`)."""
KEYPOINT_MAP_SIZE = 160
"""The registered anchor's keypoints are found on a sample about this many pixels across."""
SIFT_CONTRAST = 0.02
"""SIFT's contrast threshold for the registered anchor's keypoints: half OpenCV's default 0.04,
so that a low-contrast scene (the retina) gets keypoints enough on the small sample."""
MATCH_RATIO = 0.8
"""Lowe's ratio test: a keypoint matches its nearest reference descriptor if that is nearer than
this times the second nearest."""
MIN_INLIERS = 6
"""Matches consistent with one similarity transform needed to register an image."""
RANSAC_THRESHOLD = 3.0
"""RANSAC's reprojection threshold, in samples of the keypoint map."""
RANSAC_ITERATIONS = 500
"""RANSAC's iterations at most, per reference tried."""
REFERENCES_TRIED = 2
"""Registration is tried on this many references, those with the most matches."""


@dataclass(frozen=True)
class Anchor:
    """The salient point of one image, in full-resolution pixels (x right, y down)."""

    x: float
    y: float
    scale: float = 1.0
    """Characteristic scale relative to :data:`REFERENCE_SIGMA` (1 without similarity)."""
    angle: float = 0.0
    """Dominant gradient orientation, radians in image coordinates (0 without similarity)."""
    pixels: int = 0
    """Image pixels read to find it."""

    def place(self, dx: float, dy: float, xs: range, ys: range) -> tuple[int, int]:
        """The FOA centre at offset ``(dx, dy)`` in this frame, clipped into ``xs`` and ``ys``."""
        cos, sin = math.cos(self.angle), math.sin(self.angle)
        x = self.x + self.scale * (cos * dx - sin * dy)
        y = self.y + self.scale * (sin * dx + cos * dy)
        return (
            int(min(max(round(x), xs.start), xs.stop - 1)),
            int(min(max(round(y), ys.start), ys.stop - 1)),
        )


def map_step(width: int, height: int) -> int:
    """The sampling stride that makes the map about :data:`MAP_SIZE` samples across."""
    return max(1, math.ceil(max(width, height) / MAP_SIZE))


def _channels(small: np.ndarray) -> list[np.ndarray]:
    if small.ndim == 2 or small.shape[2] == 1:
        return [small.reshape(small.shape[:2])]
    red, green, blue = small[..., 0], small[..., 1], small[..., 2]
    return [(red + green + blue) / 3, red - green, blue - (red + green) / 2]


def normalise(feature: np.ndarray) -> np.ndarray:
    """Itti's ``N(.)``: scale to [0, 1], then weight by ``(1 - m)^2``, ``m`` the mean of the
    other local maxima, so that a map with one strong peak counts more than one with many."""
    feature = feature - feature.min()
    top = float(feature.max())
    if top <= 0.0:
        return feature
    feature = feature / top
    peaks = (feature == cv2.dilate(feature, np.ones((5, 5), np.uint8))) & (feature > 0.05)
    others = feature[peaks]
    others = others[others < 1.0]
    mean = float(others.mean()) if others.size else 0.0
    return feature * (1.0 - mean) ** 2


def saliency_map(image: np.ndarray) -> tuple[np.ndarray, int]:
    """The bottom-up saliency map of ``image`` (module docstring, steps 1-4) and its ``step``."""
    height, width = image.shape[:2]
    step = map_step(width, height)
    small = image[step // 2 :: step, step // 2 :: step].astype(np.float32)
    total = None
    for channel in _channels(small):
        feature = sum(
            normalise(
                np.abs(
                    cv2.GaussianBlur(channel, (0, 0), sigma)
                    - cv2.GaussianBlur(channel, (0, 0), sigma * SURROUND_RATIO)
                )
            )
            for sigma in CENTRE_SIGMAS
        )
        total = normalise(feature) if total is None else total + normalise(feature)
    rows, columns = total.shape
    ys, xs = np.mgrid[0:rows, 0:columns]
    border = np.minimum.reduce(
        [xs / columns, (columns - 1 - xs) / columns, ys / rows, (rows - 1 - ys) / rows]
    )
    return total * np.clip(border / BORDER_FRACTION, 0.0, 1.0), step


def _parabola_peak(left: float, centre: float, right: float) -> float:
    """Offset in (-0.5, 0.5) of the vertex of the parabola through three samples (0 if flat)."""
    curvature = left - 2.0 * centre + right
    return 0.5 * (left - right) / curvature if curvature < 0 else 0.0


def _peak(saliency: np.ndarray) -> tuple[float, float]:
    if float(saliency.max()) <= 0.0:
        return (saliency.shape[1] - 1) / 2, (saliency.shape[0] - 1) / 2
    row, column = np.unravel_index(int(np.argmax(saliency)), saliency.shape)
    x, y = float(column), float(row)
    if 0 < column < saliency.shape[1] - 1:
        x += _parabola_peak(*saliency[row, column - 1 : column + 2])
    if 0 < row < saliency.shape[0] - 1:
        y += _parabola_peak(*saliency[row - 1 : row + 2, column])
    return x, y


def _patch(image: np.ndarray, x: float, y: float, stride: int) -> np.ndarray:
    """Grey samples every ``stride`` pixels in a square of ``2 PATCH_HALF + 1`` around (x, y)."""
    offsets = np.arange(-PATCH_HALF, PATCH_HALF + 1) * stride
    columns = np.clip(np.round(x + offsets).astype(int), 0, image.shape[1] - 1)
    rows = np.clip(np.round(y + offsets).astype(int), 0, image.shape[0] - 1)
    patch = image[np.ix_(rows, columns)].astype(np.float32)
    return patch.mean(axis=2) if patch.ndim == 3 else patch


def characteristic_sigma(patch: np.ndarray) -> float:
    """The sigma of :data:`SCALE_LADDER` maximising ``|s^2 LoG|`` at the patch centre (refined
    between rungs by a parabola in log sigma)."""
    centre = patch.shape[0] // 2
    responses = []
    for sigma in SCALE_LADDER:
        blurred = cv2.GaussianBlur(patch, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
        laplacian = cv2.Laplacian(blurred, cv2.CV_32F, ksize=3)
        responses.append(abs(sigma * sigma * float(laplacian[centre, centre])))
    best = int(np.argmax(responses))
    rung = float(best)
    if 0 < best < len(SCALE_LADDER) - 1:
        rung += _parabola_peak(*responses[best - 1 : best + 2])
    return SCALE_LADDER[0] * 2.0 ** (rung / 4)


def dominant_orientation(patch: np.ndarray) -> float:
    """The peak of the magnitude- and Gaussian-weighted histogram of gradient angles (radians)."""
    gy, gx = np.gradient(cv2.GaussianBlur(patch, (0, 0), 1.0))
    magnitude, angle = np.hypot(gx, gy), np.arctan2(gy, gx)
    centre = patch.shape[0] // 2
    ys, xs = np.mgrid[0 : patch.shape[0], 0 : patch.shape[1]] - centre
    weight = magnitude * np.exp(-(xs**2 + ys**2) / (2.0 * (PATCH_HALF / 2) ** 2))
    bins = ((angle + np.pi) / (2 * np.pi) * ORIENTATION_BINS).astype(int) % ORIENTATION_BINS
    histogram = np.bincount(bins.ravel(), weights=weight.ravel(), minlength=ORIENTATION_BINS)
    smoothed = np.convolve(np.r_[histogram[-2:], histogram, histogram[:2]], np.ones(5) / 5, "valid")
    best = int(np.argmax(smoothed))
    offset = _parabola_peak(
        smoothed[best - 1], smoothed[best], smoothed[(best + 1) % ORIENTATION_BINS]
    )
    return (best + 0.5 + offset) / ORIENTATION_BINS * 2 * np.pi - np.pi


def check_image(image) -> None:
    """A ``ValueError`` unless ``image`` is a uint8 H x W, H x W x 1 or H x W x 3 array."""
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
        kind = image.dtype if isinstance(image, np.ndarray) else type(image).__name__
        raise ValueError(f"an anchor needs a uint8 image array, got {kind}")
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (1, 3)) or (
        0 in image.shape
    ):
        raise ValueError(f"an anchor needs an H x W or H x W x 3 image, got shape {image.shape}")


def find_anchor(image: np.ndarray, similarity: bool = False) -> Anchor:
    """The anchor of ``image`` (uint8 H x W or H x W x 3): its most salient point, with its scale
    and orientation when ``similarity`` (module docstring)."""
    check_image(image)
    saliency, step = saliency_map(image)
    column, row = _peak(saliency)
    x, y = step // 2 + column * step, step // 2 + row * step
    pixels = saliency.size
    if not similarity:
        return Anchor(float(x), float(y), pixels=int(pixels))
    patch = _patch(image, x, y, max(1, step // 4))
    scale = min(
        max(characteristic_sigma(patch) / REFERENCE_SIGMA, SCALE_LIMITS[0]), SCALE_LIMITS[1]
    )
    angle = dominant_orientation(patch)
    return Anchor(float(x), float(y), float(scale), float(angle), int(pixels + patch.size))


def keypoint_step(width: int, height: int) -> int:
    """The sampling stride of the registered anchor's keypoint map (about
    :data:`KEYPOINT_MAP_SIZE` samples across)."""
    return max(1, math.ceil(max(width, height) / KEYPOINT_MAP_SIZE))


_SIFT = cv2.SIFT_create(contrastThreshold=SIFT_CONTRAST)
_MATCHER = cv2.BFMatcher(cv2.NORM_L2)


def sampled_keypoints(image: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """SIFT keypoints of ``image`` sampled every :func:`keypoint_step` pixels: their positions in
    full-resolution pixels (N x 2), their descriptors (N x 128, float32) and the pixels read."""
    check_image(image)
    height, width = image.shape[:2]
    step = keypoint_step(width, height)
    grey = to_gray(np.ascontiguousarray(image[step // 2 :: step, step // 2 :: step]))
    keypoints, descriptors = _SIFT.detectAndCompute(grey, None)
    points = np.array([point.pt for point in keypoints], np.float32).reshape(-1, 2)
    if descriptors is None:
        descriptors = np.zeros((0, 128), np.float32)
    return points * step + step // 2, descriptors, int(grey.size)


@dataclass
class AnchorReferences:
    """The reference images of the registered anchor: per reference its keypoints' positions
    (full-resolution pixels) and descriptors, and its anchor ``(x, y)``."""

    points: list[np.ndarray]
    descriptors: list[np.ndarray]
    anchors: list[tuple[float, float]]

    def __post_init__(self):
        sizes = {len(self.points), len(self.descriptors), len(self.anchors)}
        if len(sizes) != 1:
            raise ValueError(f"references need as many points, descriptors and anchors, got {sizes}")
        for points, descriptors in zip(self.points, self.descriptors, strict=True):
            if points.shape != (len(descriptors), 2) or descriptors.shape[1:] != (128,):
                raise ValueError(
                    f"a reference needs N x 2 points and N x 128 descriptors, got "
                    f"{points.shape} and {descriptors.shape}"
                )
        # every reference's descriptors in one array for the matcher, each row's reference and
        # the row where each reference starts: built once, read at every image
        self._stacked = np.concatenate(self.descriptors or [np.zeros((0, 128), np.float32)])
        self._owner = np.repeat(np.arange(len(self)), [len(d) for d in self.descriptors])
        self._starts = np.cumsum([0] + [len(d) for d in self.descriptors])

    def adding(self, points: np.ndarray, descriptors: np.ndarray, anchor: tuple[float, float]):
        """These references and one more."""
        return type(self)(self.points + [points], self.descriptors + [descriptors],
                          self.anchors + [anchor])

    @classmethod
    def from_images(cls, images) -> AnchorReferences:
        """References from ``images``, in order: an image that registers to a reference already
        held shows the same scene and is skipped; any other becomes a reference, anchored at its
        saliency maximum (:func:`find_anchor`)."""
        references = cls([], [], [])
        for image in images:
            points, descriptors, _ = sampled_keypoints(image)
            size = (image.shape[1], image.shape[0])
            if references.register(points, descriptors, size) is None and len(points) >= MIN_INLIERS:
                anchor = find_anchor(image)
                references = references.adding(points, descriptors, (anchor.x, anchor.y))
        return references

    def __len__(self) -> int:
        return len(self.anchors)

    def to_dict(self) -> dict:
        """JSON-ready: OpenCV's SIFT descriptors are whole numbers 0..255, kept as such."""
        return {
            "points": [points.round(3).tolist() for points in self.points],
            "descriptors": [descriptors.astype(np.uint8).tolist() for descriptors in self.descriptors],
            "anchors": [list(anchor) for anchor in self.anchors],
        }

    @classmethod
    def from_dict(cls, data: dict) -> AnchorReferences:
        return cls(
            [np.array(points, np.float32).reshape(-1, 2) for points in data["points"]],
            [np.array(d, np.float32).reshape(-1, 128) for d in data["descriptors"]],
            [(float(x), float(y)) for x, y in data["anchors"]],
        )

    def register(
        self, points: np.ndarray, descriptors: np.ndarray, size: tuple[int, int]
    ) -> tuple[np.ndarray, float, float] | None:
        """The 2 x 3 similarity taking the pixels of the reference that the keypoints
        ``(points, descriptors)`` of an image of ``size`` ``(width, height)`` show to theirs,
        and that reference's anchor carried into the image, ``(matrix, x, y)``: of the
        :data:`REFERENCES_TRIED` references with the most ratio-tested matches, the one with
        the most RANSAC inliers, if at least :data:`MIN_INLIERS` and if it carries the
        reference's anchor inside the image (a crop of a reference may not hold its anchor);
        otherwise None."""
        width, height = size
        step = keypoint_step(width, height)
        if len(descriptors) < MIN_INLIERS or len(self._stacked) < 2:
            return None
        owner = self._owner
        pairs = _MATCHER.knnMatch(descriptors, self._stacked, k=2)
        best = np.array([first.trainIdx for first, _ in pairs])
        good = np.array([first.distance < MATCH_RATIO * second.distance for first, second in pairs])
        matched = np.bincount(owner[best[good]], minlength=len(self))
        found = None
        for reference in np.argsort(-matched, kind="stable")[:REFERENCES_TRIED]:
            if matched[reference] < MIN_INLIERS:
                break
            chosen = good & (owner[best] == reference)
            source = self.points[reference][best[chosen] - self._starts[reference]]
            matrix, inliers = cv2.estimateAffinePartial2D(
                source, points[chosen], method=cv2.RANSAC,
                ransacReprojThreshold=RANSAC_THRESHOLD * step, maxIters=RANSAC_ITERATIONS,
            )
            if matrix is None:
                continue
            x, y = matrix[:, :2] @ np.array(self.anchors[reference]) + matrix[:, 2]
            count = int(inliers.sum())
            inside = 0 <= x <= width - 1 and 0 <= y <= height - 1
            if inside and count >= MIN_INLIERS and (found is None or count > found[0]):
                found = (count, (matrix, float(x), float(y)))
        return None if found is None else found[1]


def registered_anchor(
    image: np.ndarray, references: AnchorReferences, similarity: bool = False
) -> Anchor:
    """The anchor of ``image`` re-identified by its keypoints (module docstring): the anchor of
    the reference it registers to, carried into it, with the registration's scale and rotation
    when ``similarity``; :func:`find_anchor` if it registers to none."""
    points, descriptors, pixels = sampled_keypoints(image)
    found = references.register(points, descriptors, (image.shape[1], image.shape[0]))
    if found is None:
        anchor = find_anchor(image)
        return Anchor(anchor.x, anchor.y, pixels=pixels + anchor.pixels)
    matrix, x, y = found
    if not similarity:
        return Anchor(x, y, pixels=pixels)
    scale = min(max(math.hypot(matrix[0, 0], matrix[1, 0]), SCALE_LIMITS[0]), SCALE_LIMITS[1])
    angle = math.atan2(matrix[1, 0], matrix[0, 0])
    return Anchor(x, y, float(scale), float(angle), pixels)
