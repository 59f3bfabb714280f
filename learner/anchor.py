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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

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


def find_anchor(image: np.ndarray, similarity: bool = False) -> Anchor:
    """The anchor of ``image`` (uint8 H x W or H x W x 3): its most salient point, with its scale
    and orientation when ``similarity`` (module docstring)."""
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
